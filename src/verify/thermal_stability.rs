//! Stability of the heat schemes where they fail (`verify.kind = "heat_stability"`): a body at
//! a uniform temperature whose boundaries jump to other fixed temperatures at t = 0 (every mode
//! excited), stepped at `verify.params.step_factor` times the explicit Gershgorin limit
//! `dt_G` for `verify.params.steps` steps, each step observed. The measure is the discrete
//! maximum principle: how far a temperature leaves [min, max] of the initial and boundary
//! values, over that range (0 where it holds; a run whose excursion passes 10^3 is stopped and
//! counted as diverged).
//!
//! What the theory predicts on a mesh without obtuse angles (the conductance matrix `K` an
//! M-matrix with zero row sums, so the Gershgorin row sum of node `i` is `2 K_ii` and
//! `dt_G = min C_i / K_ii`, and the largest eigenvalue of `C^-1 K` lies in
//! `[1 / dt_G, 2 / dt_G]`):
//! - explicit: bounded for `dt <= dt_G` (every coefficient of `I - dt C^-1 K` is >= 0),
//!   diverging for `dt > 2 dt_G` (beyond `2 / lambda_max`), refused above `dt_G` unless
//!   `thermal.check_time_step = false`; between the two no verdict;
//! - backward Euler: bounded at any step (`C + dt K` is an M-matrix);
//! - Crank-Nicolson: bounded for `dt <= 2 dt_G` (`C - dt K / 2` >= 0 as well); not L-stable:
//!   as `dt` grows its step tends to `2 T_steady - T_old` on the fast modes, which leaves the
//!   range next to a sharp jump, so a violation of at least 1e-3 is asserted from `100 dt_G` on
//!   (the onset is the mesh's: on the case's strip 0 up to 10 dt_G, 0.41 at 100, 0.64 at 1000).

use super::mech_common::param_f64;
use super::report::{Check, Row};
use super::VerifyOptions;
use crate::case::{Scene, Scheme, VerifySpec};
use crate::comm::Comm;
use crate::model::{build_mesh, distribute};
use crate::solver::{assemble, run_thermal, Overrides};
use crate::thermal::{BoundaryCondition, TimeFunction};
use std::time::Instant;

/// What the theory says of one setting.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    Bounded,
    Oscillates,
    Diverges,
    Refused,
    /// Between the proven limits: no assertion.
    Open,
}

impl Verdict {
    fn name(self) -> &'static str {
        match self {
            Verdict::Bounded => "bounded",
            Verdict::Oscillates => "oscillates",
            Verdict::Diverges => "diverges",
            Verdict::Refused => "refused",
            Verdict::Open => "no verdict between the limits",
        }
    }
}

/// The theory's verdict for `scheme` at `factor` times the Gershgorin limit (`checked`: the
/// step check is on; `non_obtuse`: no mesh angle above 90 degrees).
pub fn theory(scheme: Scheme, factor: f64, checked: bool, non_obtuse: bool) -> Verdict {
    match scheme {
        Scheme::Explicit if checked && factor > 1.0 => Verdict::Refused,
        _ if !non_obtuse => Verdict::Open,
        Scheme::Explicit if factor <= 1.0 => Verdict::Bounded,
        Scheme::Explicit if factor > 2.0 => Verdict::Diverges,
        Scheme::BackwardEuler => Verdict::Bounded,
        Scheme::CrankNicolson if factor <= 2.0 => Verdict::Bounded,
        Scheme::CrankNicolson if factor >= 100.0 => Verdict::Oscillates,
        _ => Verdict::Open,
    }
}

/// Excursion (over the range) beyond which a run counts as diverged and stops.
const DIVERGED: f64 = 1e3;

pub fn heat_stability(
    comm: &Comm,
    scene: &Scene,
    spec: &VerifySpec,
    _opts: &VerifyOptions,
) -> Result<Vec<Row>, String> {
    let start = Instant::now();
    let file = scene.file.display().to_string();
    let th = scene
        .thermal
        .as_ref()
        .ok_or_else(|| format!("{file}: heat_stability needs a [thermal] table"))?;
    if th.scheme == Scheme::Steady {
        return Err(format!(
            "{file}: heat_stability needs a time-marching scheme"
        ));
    }
    let factor = param_f64(scene, spec, "step_factor", 1.0)?;
    let steps = param_f64(scene, spec, "steps", 200.0)?;
    if factor.is_nan() || factor <= 0.0 || steps.is_nan() || steps < 1.0 {
        return Err(format!(
            "{file}: verify.params.step_factor must be > 0 and steps >= 1"
        ));
    }
    let steps = steps as usize;
    // the range the maximum principle allows: the initial and the boundary temperatures
    let (mut lo, mut hi) = (th.initial_temperature, th.initial_temperature);
    for (name, c) in &th.conditions {
        match c {
            BoundaryCondition::Temperature(TimeFunction::Constant(v)) => {
                lo = lo.min(*v);
                hi = hi.max(*v);
            }
            _ => {
                return Err(format!(
                    "{file}: heat_stability needs constant temperatures on every boundary with a \
                     condition ('{name}' has another)"
                ))
            }
        }
    }
    if hi <= lo {
        return Err(format!(
            "{file}: heat_stability needs a jump: the boundary temperatures equal the initial one"
        ));
    }
    let non_obtuse = build_mesh(scene)?.quality.max_angle_deg <= 90.0 + 1e-6;
    let (sub, _) = distribute(comm, scene, None)?;
    let limit = assemble(comm, scene, &sub)?.stable_time_step(comm);
    let dt = factor * limit;
    let mut s = scene.clone();
    s.end_time = steps as f64 * dt;
    let times: Vec<f64> = (1..=steps).map(|k| k as f64 * dt).collect();
    let ov = Overrides {
        scheme: None,
        time_step: Some(dt),
        automatic_step: false,
        fixed_step: true,
    };
    let mut worst = 0.0f64;
    let mut diverged: Option<f64> = None;
    const STOP: &str = "heat_stability: diverged";
    let run = run_thermal(comm, &s, &sub, &ov, &times, false, &mut |t, p| {
        let over = p.temperature[..p.n_owned]
            .iter()
            .map(|&v| match v.is_finite() {
                true => (v - hi).max(lo - v).max(0.0),
                false => f64::INFINITY,
            })
            .fold(0.0, f64::max);
        let over = comm.max(over) / (hi - lo);
        worst = worst.max(over);
        if over > DIVERGED {
            diverged = Some(t);
            return Err(STOP.into());
        }
        Ok(())
    });
    let refused = match &run {
        Err(e) if e.contains("above the explicit stable limit") => true,
        Err(e) if e.contains(STOP) => false,
        Err(e) => return Err(e.clone()),
        Ok(_) => false,
    };
    let verdict = theory(th.scheme, factor, th.check_time_step, non_obtuse);
    let setting = format!(
        "{} at {factor} x the Gershgorin limit ({limit:.3e} s)",
        th.scheme.name()
    );
    let wall = start.elapsed().as_secs_f64();
    let mut rows = Vec::new();
    if verdict == Verdict::Refused || refused {
        rows.push(Row::new(
            &scene.name,
            &format!(
                "{setting}: refused with the limit in its message (theory: {})",
                verdict.name()
            ),
            if refused { 1.0 } else { 0.0 },
            if verdict == Verdict::Refused {
                1.0
            } else {
                0.0
            },
            match verdict {
                Verdict::Refused => Check::AtLeast,
                _ => Check::AtMost,
            },
            wall,
        ));
        return Ok(rows);
    }
    let value = if diverged.is_some() {
        f64::INFINITY
    } else {
        worst
    };
    let (tolerance, how) = match verdict {
        Verdict::Bounded => (1e-9, Check::AtMost),
        Verdict::Oscillates => (1e-3, Check::AtLeast),
        Verdict::Diverges => (DIVERGED, Check::AtLeast),
        Verdict::Open | Verdict::Refused => (f64::INFINITY, Check::AtMost),
    };
    let outcome = match diverged {
        Some(t) => format!("diverged by t = {t:.3e} s"),
        None => format!("{steps} steps"),
    };
    rows.push(Row::new(
        &scene.name,
        &format!(
            "{setting}, {outcome}: max-principle violation / range (theory: {})",
            verdict.name()
        ),
        value,
        tolerance,
        how,
        wall,
    ));
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn verdicts_follow_the_limits() {
        use Scheme::*;
        assert_eq!(theory(Explicit, 1.0, true, true), Verdict::Bounded);
        assert_eq!(theory(Explicit, 1.01, true, true), Verdict::Refused);
        assert_eq!(theory(Explicit, 1.5, false, true), Verdict::Open);
        assert_eq!(theory(Explicit, 2.01, false, true), Verdict::Diverges);
        assert_eq!(theory(Explicit, 0.5, false, false), Verdict::Open);
        assert_eq!(theory(BackwardEuler, 1e4, true, true), Verdict::Bounded);
        assert_eq!(theory(CrankNicolson, 2.0, true, true), Verdict::Bounded);
        assert_eq!(theory(CrankNicolson, 50.0, true, true), Verdict::Open);
        assert_eq!(
            theory(CrankNicolson, 100.0, true, true),
            Verdict::Oscillates
        );
    }
}

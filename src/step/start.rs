//! The set-up of a run's time loop (`super::Run`): the mechanical and heat problems of a
//! scene, their steps (the heat step, or the shared step with the heat's interval in dynamic
//! coupling), the adaptive step's controller, then the state of a checkpoint or the initial
//! equilibrium and the outputs at t = 0.

use super::{Heat, HeatReport, Mechanics, Run, RunOptions, StepObserver};
use crate::case::{Coupling, Equilibrium, MechanicsSetup, Scene, Scheme, ThermalSetup};
use crate::comm::Comm;
use crate::coupled::{
    assemble_mechanics, check_step_cost, direct_linear_solves, heat_interval, restore,
    thermal_load, CoupledSummary, EnergyGuard, EquilibriumSolver, HeatClock, RunControl, RunError,
};
use crate::mechanics::newton::{NewtonSettings, NewtonSolver};
use crate::mechanics::problem::MechanicalProblem;
use crate::progress::Progress;
use crate::solver::{assemble, output_times, step_controller, thermal_time_step, theta_of};
use crate::subdomain::Subdomain;
use crate::thermal::problem::ThermalProblem;
use crate::thermal::solve::{HeatLedger, SolverSettings, ThetaWork};
use std::time::Instant;

impl<'a> Run<'a> {
    /// Sets the loop up: the problems, the steps, then the state of a checkpoint
    /// (`run_control.restart`) or the initial equilibrium and the outputs at t = 0.
    pub fn start(
        comm: &'a Comm,
        scene: &'a Scene,
        sub: &'a Subdomain,
        options: RunOptions,
        run_control: &'a mut RunControl,
        observer: &mut StepObserver,
    ) -> Result<Self, RunError> {
        let start = Instant::now();
        let me = scene.mechanics.as_ref().filter(|_| options.mechanics);
        let overrides = options.overrides;
        let scheme = scene
            .thermal
            .as_ref()
            .map(|t| overrides.scheme.unwrap_or(t.scheme));
        // the mechanics: the problem and its step
        let (problem, dt_m, limit) = match me {
            Some(me) => {
                let (p, dt_m, limit) = mechanical_problem(comm, scene, sub, me)?;
                (Some(p), dt_m, limit)
            }
            None => (None, 0.0, 0.0),
        };
        let mut thermal = match &scene.thermal {
            Some(_) => Some(assemble(comm, scene, sub)?),
            None => None,
        };
        let topo = match (&thermal, me) {
            (Some(_), Some(_)) => Some(sub.clone()),
            _ => None,
        };
        let mut summary = CoupledSummary::default();
        let mut mech = match (me, problem) {
            (Some(me), Some(p)) => {
                Some(Mechanics::new(comm, sub, me, p, dt_m, limit, &mut summary)?)
            }
            _ => None,
        };
        let coupling = me.map_or(Coupling::QuasiStatic, |m| m.coupling);
        let t0 = me.map_or(0.0, |m| m.reference_temperature);
        if let (Some(m), Some(th)) = (mech.as_mut(), &thermal) {
            thermal_load(&mut m.problem, th, t0);
        }
        let times = output_times(scene, options.extra_times);
        let mut report = HeatReport {
            scheme,
            ..Default::default()
        };
        // the thermal step (quasi-static, heat only) or the shared step (dynamic)
        let (dt, theta) = match (coupling, &scene.thermal, thermal.as_mut(), scheme) {
            (Coupling::QuasiStatic, Some(ts), Some(th), Some(scheme)) => {
                let dt = match scheme {
                    Scheme::Steady => {
                        steady_heat(comm, ts, th, mech.as_mut(), t0, &mut report)?;
                        f64::INFINITY
                    }
                    _ => {
                        let (dt, limit) =
                            thermal_time_step(comm, scene, ts, scheme, overrides, th)?;
                        report.stable_limit = limit;
                        dt
                    }
                };
                (dt, theta_of(scheme))
            }
            (_, ts, _, _) => (dt_m, ts.as_ref().map(|t| theta_of(t.scheme)).unwrap_or(0.0)),
        };
        // dynamic: the heat, a million times slower than the waves, advances every few
        // mechanical steps (its own step, at most the explicit limit)
        let mut clock = HeatClock::every_step();
        if let (Coupling::Dynamic, Some(ts), Some(th), Some(_)) =
            (coupling, &scene.thermal, thermal.as_mut(), &mech)
        {
            if ts.scheme != Scheme::Steady {
                let dt_heat = thermal_time_step(comm, scene, ts, ts.scheme, overrides, th)?.0;
                clock.every = heat_interval(dt_heat, dt_m);
            }
        }
        summary.heat_interval = clock.every;
        summary.thermal_time_step = match thermal.is_some() {
            true => dt * clock.every as f64,
            false => 0.0,
        };
        // a heat-only steady run: the one solve is its output
        let steady_only = report.steady.is_some();
        report.time_step = if steady_only { 0.0 } else { dt };
        let progress = Progress::new(
            comm,
            options.progress && !steady_only,
            scene.end_time,
            if dt.is_finite() {
                (scene.end_time / dt).ceil() as u64
            } else {
                0
            },
        );
        // quasi-static steps are equilibria, long and collective: check the clock at every one
        let progress = match me.map(|m| m.coupling) {
            Some(Coupling::QuasiStatic) => progress.with_wall_check_every(1),
            Some(Coupling::Dynamic) => progress.with_wall_check_every(16),
            None => progress,
        };
        let mut ledger = HeatLedger::default();
        if let (None, Some(th), false) = (&mech, thermal.as_ref(), steady_only) {
            ledger.stored_start = th.stored_heat(comm);
        }
        let settings = scene.thermal.as_ref().map(|t| SolverSettings {
            tolerance: t.tolerance,
            max_iterations: t.max_iterations,
        });
        // error-controlled heat steps (quasi-static, implicit schemes)
        let control = match (coupling, &scene.thermal, thermal.as_ref(), scheme) {
            (Coupling::QuasiStatic, Some(ts), Some(th), Some(scheme)) => {
                step_controller(scene, ts, scheme, overrides, th, 0.0)
            }
            _ => None,
        };
        let mut run = Run {
            comm,
            scene,
            sub,
            run_control,
            mech,
            thermal,
            topo,
            heat: Heat {
                settings,
                control,
                ledger,
                work: ThetaWork::default(),
                theta,
                t0,
                clock,
                matrix_pending: false,
            },
            report,
            times,
            next: 0,
            time: 0.0,
            dt,
            broke: 0,
            events_split: 0,
            events_before: 0,
            last_checkpoint: (0.0, Instant::now()),
            progress,
            start,
            wall_before: 0.0,
            summary,
        };
        if run.run_control.restart.is_some() {
            run.resume()?;
        } else {
            run.initial_state(observer)?;
        }
        if steady_only {
            run.next = run.times.len();
        }
        run.events_before = match (&run.heat.control, &run.mech) {
            (Some(_), Some(m)) => comm.sum_u64(m.problem.events.len() as u64),
            _ => 0,
        };
        run.last_checkpoint = (run.time, Instant::now());
        Ok(run)
    }

    /// The initial state: the equilibrium under the initial loads (quasi-static) or the forces
    /// (dynamic), the energy guard's baseline, the outputs at t = 0.
    fn initial_state(&mut self, observer: &mut StepObserver) -> Result<(), RunError> {
        let comm = self.comm;
        if let Some(m) = self.mech.as_mut() {
            if m.me.coupling == Coupling::QuasiStatic {
                m.equilibrium.solve(
                    comm,
                    &mut m.problem,
                    self.time,
                    0.0,
                    &mut m.guard,
                    &mut self.broke,
                    &mut self.summary,
                )?;
            } else {
                m.problem.compute_forces(comm, self.time);
            }
            // the energy at the start, the baseline of the energy guard
            let e0 = m.problem.energies(comm);
            m.guard.initial = Some(
                e0.kinetic + e0.elastic + e0.joint - e0.external_work + e0.damping
                    - e0.contact_work,
            );
        }
        while self.next < self.times.len() && self.times[self.next] <= 0.0 {
            self.output_now(0.0, observer)?;
        }
        Ok(())
    }

    /// The state of the checkpoint `run_control.restart` (checkpoints are taken where the
    /// heat is current).
    fn resume(&mut self) -> Result<(), RunError> {
        let comm = self.comm;
        let mut ck = self.run_control.restart.take().expect("a checkpoint");
        let m = self.mech.as_mut().ok_or("the case has no mechanics")?;
        let heat_history = std::mem::take(&mut ck.heat_history);
        let heat_blind = ck.heat_blind.take();
        let s = restore(
            comm,
            self.scene,
            self.topo.as_mut(),
            ck,
            &mut m.problem,
            &mut self.thermal,
            m.equilibrium.newton.as_mut(),
        )?;
        self.time = s.time;
        self.heat.clock.from = s.time;
        self.events_split = m.problem.events.len();
        // the outputs up to the checkpoint are written (the schedule may have changed)
        self.next = self.times.iter().take_while(|&&t| t <= s.time).count();
        self.dt = s.dt;
        self.wall_before = s.wall_s;
        self.heat.ledger = HeatLedger {
            stored_start: s.ledger[0],
            boundary_in: s.ledger[1],
            fixed_in: s.ledger[2],
        };
        m.guard.initial = s.guard_initial;
        if let (Some(ctl), Some(th)) = (self.heat.control.as_mut(), self.thermal.as_mut()) {
            let states = heat_history
                .iter()
                .map(|c| th.nodes_from_corners(comm, c))
                .collect();
            let log = s.summary.adaptive.clone().unwrap_or_default();
            ctl.restore(s.heat_history_times.clone(), states, s.dt, log);
            if let Some(b) = &heat_blind {
                let v = th.nodes_from_corners(comm, b);
                ctl.set_blind(&v, th.n_owned);
            }
            // the closure the restore set is the checkpoint's, not a change
            th.take_changed_nodes();
        }
        self.summary = CoupledSummary {
            restarts: s.summary.restarts + 1,
            ..s.summary
        };
        Ok(())
    }
}

impl<'a> Mechanics<'a> {
    /// The equilibrium solver of `problem` (Newton quasi-static where asked), and the run's
    /// mechanical settings into the summary.
    fn new(
        comm: &Comm,
        sub: &Subdomain,
        me: &'a MechanicsSetup,
        mut problem: MechanicalProblem,
        dt_m: f64,
        limit: f64,
        summary: &mut CoupledSummary,
    ) -> Result<Self, RunError> {
        let tied = problem.ties.is_some();
        let newton = match (me.coupling, me.equilibrium) {
            (Coupling::QuasiStatic, Equilibrium::Newton) => Some(NewtonSolver::new(
                comm,
                &mut problem,
                NewtonSettings {
                    tolerance: me.residual_tolerance,
                    max_iterations: me.max_newton_iterations,
                    damage_tolerance: me.damage_tolerance,
                    max_passes: me.max_damage_passes,
                    reuse_tangent: me.reuse_tangent,
                    damage_acceleration: me.damage_acceleration,
                    direct: direct_linear_solves(me.linear_solver, sub.n_triangles_global, tied),
                    ..Default::default()
                },
            )?),
            _ => None,
        };
        *summary = CoupledSummary {
            coupling: match me.coupling {
                Coupling::QuasiStatic => "quasi_static".into(),
                Coupling::Dynamic => "dynamic".into(),
            },
            equilibrium: match (me.coupling, me.equilibrium) {
                (Coupling::Dynamic, _) => "none".into(),
                (_, Equilibrium::Newton) => "newton".into(),
                (_, Equilibrium::Relaxation) => "relaxation".into(),
            },
            linear_solver: match &newton {
                Some(n) if n.settings.direct => "direct".into(),
                Some(_) => "krylov".into(),
                None => String::new(),
            },
            mechanical_time_step: dt_m,
            mechanical_stable_limit: limit,
            ..Default::default()
        };
        let ae: f64 = (0..problem.n_tri)
            .map(|t| problem.geom.area[t] * problem.mats[problem.tri_mat[t] as usize].young)
            .sum();
        let guard = EnergyGuard {
            initial: None,
            floor: 1e-18 * comm.sum(ae),
        };
        Ok(Mechanics {
            problem,
            equilibrium: EquilibriumSolver {
                me,
                newton,
                dt_m,
                limit,
            },
            guard,
            me,
            limit,
        })
    }
}

/// The mechanical problem of a scene and its step: the requested one (refused above the
/// stable limit where checked) or `safety` of the limit. Returns the problem, the step and
/// the stable limit.
fn mechanical_problem(
    comm: &Comm,
    scene: &Scene,
    sub: &Subdomain,
    me: &MechanicsSetup,
) -> Result<(MechanicalProblem, f64, f64), RunError> {
    let mech = assemble_mechanics(comm, scene, sub)?;
    let limit = mech.stable_time_step(comm);
    let dt_m = match me.time_step {
        Some(dt) if dt > limit && me.check_time_step => {
            return Err(RunError::StepAboveLimit {
                file: scene.file.display().to_string(),
                dt,
                limit,
            })
        }
        Some(dt) => dt,
        None => me.safety / 0.85 * limit,
    };
    check_step_cost(comm, scene, &mech, limit, dt_m)?;
    Ok((mech, dt_m, limit))
}

/// The steady heat solve of a steady scheme at the start: with mechanics, the thermal load
/// from it; heat only, the solve is the run (into `report`).
fn steady_heat(
    comm: &Comm,
    ts: &ThermalSetup,
    th: &mut ThermalProblem,
    mech: Option<&mut Mechanics>,
    t0: f64,
    report: &mut HeatReport,
) -> Result<(), RunError> {
    let st = SolverSettings {
        tolerance: ts.tolerance,
        max_iterations: ts.max_iterations,
    };
    let r = th.steady_solve(comm, 0.0, st)?;
    if !r.converged {
        return Err(format!(
            "steady heat solve did not converge: relative residual {:.3e} after {} \
             iterations (tolerance {:.1e}); raise thermal.max_iterations or the tolerance",
            r.relative_residual, r.iterations, st.tolerance
        )
        .into());
    }
    match mech {
        Some(m) => {
            thermal_load(&mut m.problem, th, t0);
            Ok(())
        }
        None => {
            report.steady = Some(r);
            Ok(())
        }
    }
}

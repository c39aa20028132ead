//! The time loop of every run (`run`, `verify` and `bench` alike): [`Run::start`] sets it up
//! from a scene (heat and mechanics each optional: a heat-only scene runs the same loop with
//! no mechanics, a mechanics-only one with no heat), restarts it from a checkpoint or brings
//! it to its initial equilibrium; [`Run::step`] takes one step, which reads like the method:
//! heat -> triangle temperatures -> equilibrium or explicit step (an adaptive heat step that
//! broke a burst of joints taken again shorter) -> fracture bookkeeping -> crack closure ->
//! guard -> output -> checkpoint; [`Run::finish`] gives the summary. The pieces are in
//! `crate::coupled` (mechanics, equilibrium, guard, checkpoints) and `crate::solver` (heat
//! steps); the kernels they call see MPI only through the `Comm` they are handed.

use crate::bookkeeping::split_thermal_nodes;
use crate::case::{Coupling, Equilibrium, MechanicsSetup, Scene, Scheme};
use crate::comm::Comm;
use crate::coupled::{
    assemble_mechanics, check_step_cost, contact_check, count_activations, direct_linear_solves,
    gather_events, heat_interval, restore, thermal_from_corners, thermal_load,
    update_crack_closure, write_checkpoint, ContactSummary, CoupledSummary, EnergyGuard,
    EquilibriumSolver, HeatClock, LoopState, RunControl, RunFailure,
};
use crate::mechanics::newton::{NewtonSettings, NewtonSolver};
use crate::mechanics::problem::{MechanicalProblem, MechanicalSnapshot};
use crate::progress::Progress;
use crate::solver::{
    assemble, controlled_theta_step, output_times, step_controller, step_towards,
    thermal_time_step, theta_of, Overrides,
};
use crate::subdomain::Subdomain;
use crate::thermal::problem::ThermalProblem;
use crate::thermal::solve::{CgResult, HeatLedger, SolverSettings, ThetaWork};
use crate::thermal::StepController;
use std::time::Instant;

/// Called at every output time with the heat state (if heat runs) and the mechanical state
/// (if mechanics runs).
pub type StepObserver<'a> = dyn FnMut(f64, Option<&ThermalProblem>, Option<&mut MechanicalProblem>) -> Result<(), String>
    + 'a;

/// What a run is asked for beside its scene.
pub struct RunOptions<'a> {
    pub overrides: &'a Overrides,
    /// Output times beside the scene's (verification).
    pub extra_times: &'a [f64],
    /// Print progress.
    pub progress: bool,
    /// Run the scene's mechanics (false: its heat alone).
    pub mechanics: bool,
}

/// The mechanics of a run: the problem, its equilibrium solver and its energy guard.
pub struct Mechanics<'a> {
    pub problem: MechanicalProblem,
    equilibrium: EquilibriumSolver<'a>,
    guard: EnergyGuard,
    me: &'a MechanicsSetup,
    /// The stable mechanical step at the start (the guard's report at output times).
    limit: f64,
}

/// The heat of a run: its solver settings, the adaptive step's controller and its accounts.
struct Heat {
    settings: Option<SolverSettings>,
    control: Option<StepController>,
    ledger: HeatLedger,
    work: ThetaWork,
    theta: f64,
    /// The reference temperature of the thermal load.
    t0: f64,
    clock: HeatClock,
    /// The next heat step builds the heat matrix of a new topology (timed for the summary).
    matrix_pending: bool,
}

/// One step taken: its length, the time reached, whether the heat advanced.
#[derive(Clone, Copy)]
struct Taken {
    dt: f64,
    time: f64,
    heat_advanced: bool,
}

/// The state before a heat step that an adaptive step may go back to.
struct RetakePoint {
    control: StepController,
    mech: MechanicalSnapshot,
    load: Option<Vec<f64>>,
    ledger: HeatLedger,
    broke: usize,
}

/// What a heat-only run reports beside the loop's summary.
#[derive(Clone, Debug, Default)]
pub struct HeatReport {
    pub scheme: Option<Scheme>,
    /// The heat step (s) and the explicit stable limit (s), when computed.
    pub time_step: f64,
    pub stable_limit: Option<f64>,
    pub cg_iterations: u64,
    /// The steady solve of a heat-only steady run.
    pub steady: Option<CgResult>,
}

/// A finished run: its summary and its final state.
pub struct Finished {
    pub summary: CoupledSummary,
    pub thermal: Option<ThermalProblem>,
    pub mech: Option<MechanicalProblem>,
    pub ledger: HeatLedger,
    pub heat: HeatReport,
}

/// The time loop of a run on this rank's subdomain (collective throughout).
pub struct Run<'a> {
    comm: &'a Comm,
    scene: &'a Scene,
    sub: &'a Subdomain,
    run_control: &'a mut RunControl,
    pub mech: Option<Mechanics<'a>>,
    pub thermal: Option<ThermalProblem>,
    /// The thermal topology the bookkeeping splits as joints break (mechanics keeps `sub`).
    topo: Option<Subdomain>,
    heat: Heat,
    report: HeatReport,
    times: Vec<f64>,
    next: usize,
    time: f64,
    /// The step (heat step quasi-static, shared step dynamic).
    dt: f64,
    /// Joints broken since the thermal topology was last rebuilt (this rank's view), and the
    /// crack events (owned joints) the bookkeeping has split thermal nodes across.
    broke: usize,
    events_split: usize,
    /// Crack events so far (global), for the adaptive step's burst rule.
    events_before: u64,
    last_checkpoint: (f64, Instant),
    progress: Progress,
    start: Instant,
    /// Wall seconds of the segments before a restart.
    wall_before: f64,
    pub summary: CoupledSummary,
}

impl<'a> Run<'a> {
    /// One step from the current time towards the next output time.
    pub fn step(&mut self, observer: &mut StepObserver) -> Result<(), RunFailure> {
        let target = self.times[self.next];
        let step = loop {
            let before = self.retake_point();
            let step = self.heat(target)?;
            self.triangle_temperatures(step);
            self.equilibrium_or_explicit_step(step)?;
            if !self.burst_retaken(before, step) {
                break step;
            }
        };
        self.time = step.time;
        self.count_step();
        // the thermal topology is current at every quasi-static step, every 100th dynamic one
        let current = self.topology_current();
        if current {
            self.fracture()?;
        }
        self.crack_closure();
        if self.time >= target {
            self.guard(step)?;
            self.output(observer)?;
        }
        if current {
            self.checkpoint()?;
        }
        Ok(())
    }

    /// Whether the run has reached its end (or a stop signal ended it after a checkpoint).
    pub fn done(&self) -> bool {
        self.next >= self.times.len() || self.summary.interrupted.is_some()
    }

    /// Sets the loop up: the problems, the steps, then the state of a checkpoint
    /// (`run_control.restart`) or the initial equilibrium and the outputs at t = 0.
    pub fn start(
        comm: &'a Comm,
        scene: &'a Scene,
        sub: &'a Subdomain,
        options: RunOptions,
        run_control: &'a mut RunControl,
        observer: &mut StepObserver,
    ) -> Result<Self, RunFailure> {
        let start = Instant::now();
        let me = scene.mechanics.as_ref().filter(|_| options.mechanics);
        let overrides = options.overrides;
        let scheme = scene
            .thermal
            .as_ref()
            .map(|t| overrides.scheme.unwrap_or(t.scheme));
        // the mechanics: the problem and its step
        let mut problem = None;
        let (mut dt_m, mut limit) = (0.0, 0.0);
        if let Some(me) = me {
            let mech = assemble_mechanics(comm, scene, sub)?;
            limit = mech.stable_time_step(comm);
            dt_m = match me.time_step {
                Some(dt) if dt > limit && me.check_time_step => {
                    return Err(format!(
                        "{}: mechanics.time_step = {dt:e} s is above the stable limit \
                         {limit:.6e} s (element size, modulus, joint penalty and damping): use \
                         at most that",
                        scene.file.display()
                    )
                    .into())
                }
                Some(dt) => dt,
                None => me.safety / 0.85 * limit,
            };
            check_step_cost(comm, scene, &mech, limit, dt_m)?;
            problem = Some(mech);
        }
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
                        let st = SolverSettings {
                            tolerance: ts.tolerance,
                            max_iterations: ts.max_iterations,
                        };
                        let r = th.steady_solve(comm, 0.0, st)?;
                        match mech.as_mut() {
                            Some(_) if !r.converged => {
                                return Err(format!(
                                    "steady heat solve did not converge (relative residual \
                                     {:.3e})",
                                    r.relative_residual
                                )
                                .into())
                            }
                            Some(m) => thermal_load(&mut m.problem, th, t0),
                            None if !r.converged => {
                                return Err(format!(
                                    "steady solve did not converge: relative residual {:.3e} \
                                     after {} iterations (tolerance {:.1e}); raise \
                                     thermal.max_iterations or the tolerance",
                                    r.relative_residual, r.iterations, st.tolerance
                                )
                                .into())
                            }
                            None => report.steady = Some(r),
                        }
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
    fn initial_state(&mut self, observer: &mut StepObserver) -> Result<(), RunFailure> {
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
    fn resume(&mut self) -> Result<(), RunFailure> {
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

    /// With adaptive heat steps and mechanics, the state a step may be taken again from.
    fn retake_point(&self) -> Option<RetakePoint> {
        let (ctl, m) = (self.heat.control.as_ref()?, self.mech.as_ref()?);
        Some(RetakePoint {
            control: ctl.before_step(),
            mech: m.problem.snapshot(),
            load: m
                .equilibrium
                .newton
                .as_ref()
                .and_then(|n| n.load_path().map(<[f64]>::to_vec)),
            ledger: self.heat.ledger,
            broke: self.broke,
        })
    }

    /// The heat step from the current time towards `target` (the step `dt`, or the
    /// controller's: an adaptive step is taken again shorter until its error estimate passes).
    /// Dynamic coupling with a heat interval: the heat catches up at every `every`-th shared
    /// step (counted over the run, so the heat is current at every 100th) and at output times,
    /// from where its temperatures are.
    fn heat(&mut self, target: f64) -> Result<Taken, RunFailure> {
        let comm = self.comm;
        let time = self.time;
        let (mut step, mut reaches_target) = step_towards(time, target, self.dt);
        let heat_start = Instant::now();
        let h = &mut self.heat;
        let sub_cycled = h.clock.every > 1;
        let t_end = if reaches_target { target } else { time + step };
        let due =
            !sub_cycled || (self.summary.steps + 1).is_multiple_of(h.clock.every) || reaches_target;
        let mut heat_advanced = false;
        if let (true, Some(th), Some(st)) = (due, self.thermal.as_mut(), h.settings) {
            let (from, length) = match sub_cycled {
                true => (h.clock.from, t_end - h.clock.from),
                false => (time, step),
            };
            if h.theta == 0.0 {
                th.explicit_step(comm, from, length, &mut h.ledger);
            } else {
                let (control, until, want) = match sub_cycled {
                    true => (None, t_end, length),
                    false => (h.control.as_mut(), target, self.dt),
                };
                let (s, reaches, r) = controlled_theta_step(
                    comm,
                    th,
                    control,
                    from,
                    until,
                    want,
                    h.theta,
                    st,
                    &mut h.ledger,
                    &mut h.work,
                )?;
                if !sub_cycled {
                    (step, reaches_target) = (s, reaches);
                }
                self.report.cg_iterations += r.iterations as u64;
                self.summary.heat_matrix_s = r.assembly_s + r.setup_s;
                if !r.converged {
                    return Err(cg_failure(from, &r, st, self.mech.is_some()).into());
                }
            }
            if sub_cycled {
                h.clock.from = t_end;
            }
            heat_advanced = true;
        }
        if self.thermal.is_some() {
            self.summary.heat_s += heat_start.elapsed().as_secs_f64();
        }
        let time = if reaches_target { target } else { time + step };
        Ok(Taken {
            dt: step,
            time,
            heat_advanced,
        })
    }

    /// The triangles' temperature rise from the heat just taken (the thermal load).
    fn triangle_temperatures(&mut self, step: Taken) {
        if let (true, Some(m), Some(th)) = (step.heat_advanced, self.mech.as_mut(), &self.thermal) {
            let start = Instant::now();
            thermal_load(&mut m.problem, th, self.heat.t0);
            self.summary.heat_s += start.elapsed().as_secs_f64();
        }
    }

    /// The mechanics at the new time: the quasi-static equilibrium, or one explicit step.
    fn equilibrium_or_explicit_step(&mut self, step: Taken) -> Result<(), RunFailure> {
        let comm = self.comm;
        let Some(m) = self.mech.as_mut() else {
            return Ok(());
        };
        let (time, dt) = (step.time, step.dt);
        match m.me.coupling {
            Coupling::QuasiStatic => {
                m.equilibrium.solve(
                    comm,
                    &mut m.problem,
                    time,
                    dt,
                    &mut m.guard,
                    &mut self.broke,
                    &mut self.summary,
                )?;
            }
            Coupling::Dynamic => {
                self.broke += explicit_step(comm, &mut m.problem, time, dt)?;
                self.summary.mechanical_steps += 1;
                if self.summary.mechanical_steps.is_multiple_of(200) {
                    m.guard
                        .check(comm, &mut m.problem, time, dt, m.equilibrium.limit)?;
                }
            }
        }
        Ok(())
    }

    /// With adaptive heat steps, a step whose equilibrium broke more than `burst` joints goes
    /// back to the state before it (to be taken again shorter). Returns whether it did.
    fn burst_retaken(&mut self, before: Option<RetakePoint>, step: Taken) -> bool {
        let comm = self.comm;
        let (Some(ctl), Some(m), Some(b)) =
            (self.heat.control.as_mut(), self.mech.as_mut(), before)
        else {
            return false;
        };
        let events = comm.sum_u64(m.problem.events.len() as u64);
        if ctl.burst(events - self.events_before, step.dt) {
            if let Some(th) = self.thermal.as_mut() {
                th.temperature.copy_from_slice(b.control.last_state());
            }
            ctl.retract(b.control);
            m.problem.restore_snapshot(comm, &b.mech);
            if let Some(n) = m.equilibrium.newton.as_mut() {
                n.set_load_path(b.load);
            }
            (self.heat.ledger, self.broke) = (b.ledger, b.broke);
            return true;
        }
        self.events_before = events;
        self.dt = ctl.dt;
        false
    }

    /// Counts the step in (the heat matrix a rebuild left to it timed) and shows progress.
    fn count_step(&mut self) {
        if let (true, Some(row)) = (
            self.heat.matrix_pending,
            self.summary.bookkeeping_steps.last_mut(),
        ) {
            row[6] = self.summary.heat_matrix_s;
            self.heat.matrix_pending = false;
        }
        self.summary.steps += 1;
        let cracks = self.mech.as_ref().map(|m| m.problem.events.len() as u64);
        self.progress
            .tick(self.comm, self.time, self.summary.steps, cracks);
    }

    /// Whether the thermal topology may be rebuilt and a checkpoint taken now: at every
    /// quasi-static step, at every 100th dynamic one (where the heat is current).
    fn topology_current(&self) -> bool {
        match &self.mech {
            Some(m) if m.me.coupling == Coupling::Dynamic => self.summary.steps.is_multiple_of(100),
            _ => true,
        }
    }

    /// Fracture bookkeeping: splits the thermal nodes across newly broken joints on the ranks
    /// that hold them, then assembles the thermal problem again.
    fn fracture(&mut self) -> Result<(), RunFailure> {
        let comm = self.comm;
        let rebuild = self.thermal.is_some() && self.mech.is_some() && comm.any(self.broke > 0);
        let (true, Some(th), Some(topo), Some(m)) = (
            rebuild,
            self.thermal.as_mut(),
            self.topo.as_mut(),
            self.mech.as_ref(),
        ) else {
            return Ok(());
        };
        let (time, summary) = (self.time, &mut self.summary);
        let t_rebuild = Instant::now();
        self.broke = 0;
        let mech = &m.problem;
        let new: Vec<u64> = mech.events[self.events_split..]
            .iter()
            .map(|e| e.joint as u64)
            .collect();
        self.events_split = mech.events.len();
        let split = split_thermal_nodes(comm, topo, &new);
        let t_assembly = Instant::now();
        let mut p = thermal_from_corners(comm, self.scene, topo, &th.corner_temperatures(), time)?;
        let assembly_s = t_assembly.elapsed().as_secs_f64();
        let joints = comm.sum_u64(new.len() as u64);
        summary.split_joints += joints;
        summary.bookkeeping_steps.push([
            time,
            joints as f64,
            split.exchange_s,
            split.rebind_s,
            split.lists_s,
            assembly_s,
            0.0,
        ]);
        let theta = self.heat.theta;
        self.heat.matrix_pending = theta > 0.0;
        if theta == 0.0 {
            self.dt = self.dt.min(0.9 * p.stable_time_step(comm));
        }
        if let Some(ctl) = self.heat.control.as_mut() {
            // the step history onto the new thermal nodes
            ctl.restart_history();
            ctl.remap(|v| p.nodes_from_corners(comm, &th.corners_of(v)));
        }
        *th = p;
        summary.thermal_rebuilds += 1;
        summary.bookkeeping_s += t_rebuild.elapsed().as_secs_f64();
        Ok(())
    }

    /// Heat through the crack faces that touch now.
    fn crack_closure(&mut self) {
        if let (Some(th), Some(m)) = (self.thermal.as_mut(), &self.mech) {
            update_crack_closure(self.comm, th, &m.problem);
        }
    }

    /// At an output time: the mechanics' energy guard; without mechanics, the temperatures
    /// must be finite.
    fn guard(&mut self, step: Taken) -> Result<(), RunFailure> {
        let comm = self.comm;
        match (self.mech.as_mut(), &self.thermal) {
            (Some(m), _) => m
                .guard
                .check(comm, &mut m.problem, self.time, step.dt, m.limit),
            (None, Some(p)) => {
                match comm.any(p.temperature[..p.n_owned].iter().any(|t| !t.is_finite())) {
                    true => Err(format!(
                        "the temperature became NaN or infinite by t = {:e} s",
                        self.time
                    )
                    .into()),
                    false => Ok(()),
                }
            }
            (None, None) => Ok(()),
        }
    }

    /// The output at the output time reached.
    fn output(&mut self, observer: &mut StepObserver) -> Result<(), RunFailure> {
        self.output_now(self.time, observer)
    }

    fn output_now(&mut self, time: f64, observer: &mut StepObserver) -> Result<(), RunFailure> {
        observer(
            time,
            self.thermal.as_ref(),
            self.mech.as_mut().map(|m| &mut m.problem),
        )?;
        self.summary.outputs += 1;
        self.next += 1;
        Ok(())
    }

    /// A checkpoint: on a stop signal, and every checkpoint_interval (simulated) or
    /// checkpoint_wall (wall-clock) seconds (the thermal topology is current here).
    fn checkpoint(&mut self) -> Result<(), RunFailure> {
        let comm = self.comm;
        let (Some(plan), Some(m)) = (&self.run_control.checkpoints, self.mech.as_mut()) else {
            return Ok(());
        };
        let signal = match self.run_control.stop_on_signal {
            true => comm.max_u64(crate::signals::requested().unwrap_or(0) as u64),
            false => 0,
        };
        let time = self.time;
        let last = self.last_checkpoint;
        let sim_due = plan
            .interval
            .is_some_and(|i| time - last.0 >= i * (1.0 - 1e-12));
        let wall_due = plan
            .wall
            .is_some_and(|w| comm.any(last.1.elapsed().as_secs_f64() >= w));
        if signal == 0 && !sim_due && !wall_due {
            return Ok(());
        }
        let summary = &mut self.summary;
        let t_checkpoint = Instant::now();
        summary.checkpoints += 1;
        summary.wall_s = self.wall_before + self.start.elapsed().as_secs_f64();
        count_activations(comm, &m.problem, summary);
        summary.adaptive = self.heat.control.as_ref().map(|c| c.log.clone());
        let loop_state = LoopState {
            time,
            dt: self.dt,
            ledger: &self.heat.ledger,
            guard_initial: m.guard.initial,
            summary,
            control: self.heat.control.as_ref(),
        };
        let path = write_checkpoint(
            comm,
            plan,
            self.sub,
            &self.run_control.case_text,
            &mut m.problem,
            self.thermal.as_ref(),
            m.equilibrium.newton.as_ref(),
            loop_state,
        )?;
        summary.last_checkpoint = Some(path);
        summary.checkpoint_s += t_checkpoint.elapsed().as_secs_f64();
        self.last_checkpoint = (time, Instant::now());
        if signal > 0 {
            summary.interrupted = Some(signal as i32);
        }
        Ok(())
    }

    /// The summary of the run (collective), and its final state.
    pub fn finish(mut self) -> Finished {
        let comm = self.comm;
        self.progress.finish();
        let summary = &mut self.summary;
        summary.adaptive = self.heat.control.map(|c| c.log);
        summary.end_time = self.time;
        if let Some(m) = self.mech.as_mut() {
            let mech = &mut m.problem;
            count_activations(comm, mech, summary);
            summary.energy = mech.energies(comm);
            summary.broken_joints = comm.sum_u64(mech.broken_owned().len() as u64);
            summary.broken_length = comm.sum(
                (0..mech.joints.len())
                    .filter(|&j| {
                        mech.state.broken[j] && (mech.joint_tri[j][0] as usize) < mech.n_tri
                    })
                    .map(|j| mech.joints.h[j])
                    .sum(),
            );
            summary.crack_events = gather_events(comm, mech);
            let n_global = self.sub.n_triangles_global;
            summary.contact = mech.contact.as_ref().map(|c| {
                let participants = comm.sum_u64(c.participants.len() as u64);
                ContactSummary {
                    participants,
                    share: participants as f64 / n_global as f64,
                    rebuilds: comm.max_u64(c.stats.rebuilds),
                    pairs: comm.sum_u64(c.stats.pairs as u64),
                    touching: comm.sum_u64(c.stats.touching as u64),
                    ghosts: comm.sum_u64(c.stats.ghosts as u64),
                    work: summary.energy.contact_work,
                }
            });
        }
        summary.wall_s = self.wall_before + self.start.elapsed().as_secs_f64();
        Finished {
            summary: self.summary,
            thermal: self.thermal,
            mech: self.mech.map(|m| m.problem),
            ledger: self.heat.ledger,
            heat: self.report,
        }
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
    ) -> Result<Self, RunFailure> {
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

/// One explicit mechanical step of `dt` to `time`: the central difference, then the forces at
/// the new positions (contact included). Returns the joints that broke.
pub fn explicit_step(
    comm: &Comm,
    mech: &mut MechanicalProblem,
    time: f64,
    dt: f64,
) -> Result<usize, RunFailure> {
    mech.advance(comm, dt);
    let broke = mech.compute_forces(comm, time);
    contact_check(mech, time)?;
    Ok(broke)
}

/// The message of a heat step whose CG solve did not converge.
fn cg_failure(from: f64, r: &CgResult, st: SolverSettings, mechanics: bool) -> String {
    match mechanics {
        true => format!(
            "CG did not converge at t = {from:e} s (relative residual {:.3e})",
            r.relative_residual
        ),
        false => format!(
            "CG did not converge at t = {from:e} s: relative residual {:.3e} after {} \
             iterations (tolerance {:.1e})",
            r.relative_residual, r.iterations, st.tolerance
        ),
    }
}

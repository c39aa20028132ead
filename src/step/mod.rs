//! The time loop of every run (`run`, `verify` and `bench` alike): [`Run::start`]
//! (`start.rs`) sets it up from a scene (heat and mechanics each optional: a heat-only scene
//! runs the same loop with no mechanics, a mechanics-only one with no heat), restarts it from a
//! checkpoint or brings it to its initial equilibrium; [`Run::step`] takes one step, which
//! reads like the method: heat -> triangle temperatures -> equilibrium or explicit step (an
//! adaptive heat step that broke a burst of joints taken again shorter) -> fracture
//! bookkeeping -> crack closure -> guard -> output -> checkpoint; [`Run::finish`] gives the
//! summary. The pieces are in `crate::coupled` (mechanics, equilibrium, guard, checkpoints)
//! and `crate::solver` (heat steps); the kernels they call see MPI only through the `Comm`
//! they are handed.

mod start;
pub mod tally;

use crate::bookkeeping::split_thermal_nodes;
use crate::case::{Coupling, MechanicsSetup, Scene, Scheme};
use crate::comm::Comm;
use crate::coupled::{
    contact_check, count_activations, gather_events, thermal_from_corners, thermal_load,
    update_crack_closure, write_checkpoint, ContactSummary, CoupledSummary, EnergyGuard,
    EquilibriumSolver, HeatClock, LoopState, RunControl, RunError,
};
use crate::mechanics::problem::{MechanicalProblem, MechanicalSnapshot};
use crate::progress::Progress;
use crate::solver::{controlled_theta_step, step_towards, Overrides};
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
    pub fn step(&mut self, observer: &mut StepObserver) -> Result<(), RunError> {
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
    fn heat(&mut self, target: f64) -> Result<Taken, RunError> {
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
                    return Err(cg_failure(from, &r, st).into());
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
    fn equilibrium_or_explicit_step(&mut self, step: Taken) -> Result<(), RunError> {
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
    fn fracture(&mut self) -> Result<(), RunError> {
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
    fn guard(&mut self, step: Taken) -> Result<(), RunError> {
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
    fn output(&mut self, observer: &mut StepObserver) -> Result<(), RunError> {
        self.output_now(self.time, observer)
    }

    fn output_now(&mut self, time: f64, observer: &mut StepObserver) -> Result<(), RunError> {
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
    fn checkpoint(&mut self) -> Result<(), RunError> {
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
        tally::record(summary.steps, summary.mechanical_steps);
        Finished {
            summary: self.summary,
            thermal: self.thermal,
            mech: self.mech.map(|m| m.problem),
            ledger: self.heat.ledger,
            heat: self.report,
        }
    }
}

/// One explicit mechanical step of `dt` to `time`: the central difference, then the forces at
/// the new positions (contact included). Returns the joints that broke.
pub fn explicit_step(
    comm: &Comm,
    mech: &mut MechanicalProblem,
    time: f64,
    dt: f64,
) -> Result<usize, RunError> {
    mech.advance(comm, dt);
    let broke = mech.compute_forces(comm, time);
    contact_check(mech, time)?;
    Ok(broke)
}

/// The message of a heat step whose CG solve did not converge.
fn cg_failure(from: f64, r: &CgResult, st: SolverSettings) -> String {
    format!(
        "CG did not converge at t = {from:e} s: relative residual {:.3e} after {} iterations \
         (tolerance {:.1e})",
        r.relative_residual, r.iterations, st.tolerance
    )
}

//! Error-controlled heat steps for the implicit schemes (`[thermal.adaptive]`): the local error
//! of a step is estimated from the step's result and the accepted states before it, a step whose
//! estimate exceeds the tolerance is taken again shorter, and the next step is sized from the
//! estimate; a step whose equilibrium breaks more than `burst` joints is taken again shorter
//! (the caller puts the mechanical state back).
//!
//! The estimate (Milne's device with an extrapolating predictor): the polynomial through the
//! last `m = p + 1` accepted states (p: the scheme's order, 1 backward Euler, 2 Crank-Nicolson)
//! extrapolated to the new time differs from the exact solution by `-Pi/m! y^(m)`, with
//! `Pi = prod (t_new - t_i)`; the scheme's local error is `C dt^m y^(m)` (C = 1/2 backward Euler,
//! 1/12 Crank-Nicolson). Their difference is the difference of the computed state and the
//! prediction, so the local error is `|T - P| C dt^m / (C dt^m + Pi/m!)`, with no extra solve.
//! Prescribed nodes are left out (their values are exact). The first `m - 1` steps, before the
//! history is long enough, keep the initial step. A change of the heat operator is a kink in
//! the solution that no shorter step removes (measured on the main job: counted as error, it
//! had 176 of 480 steps taken again, down to 0.08 s): where crack faces open or close (gap
//! conductance), the nodes it touches are left out of the estimate until the history lies
//! after the change (`m - 1` steps); a new thermal topology (joints broke) restarts the history.
//!
//! Cost: one pass over the owned nodes per step and `m` stored copies of the temperature;
//! a rejected step repeats its solve (and the step after it does not grow). Steps stay
//! unchanged while the proposed change is within [1, 1.2) (no new matrix and multigrid set-up
//! for a small change).
//!
//! Plain functions over slices and one serial type; the caller takes the global maximum.

/// The settings of `[thermal.adaptive]` (the defaults that need the end time stay `None`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AdaptiveStep {
    /// Largest estimated local error of one step (K, max over nodes).
    pub tolerance: f64,
    pub initial_step: Option<f64>,
    pub min_step: Option<f64>,
    pub max_step: Option<f64>,
    /// Most joints one heat step may break (more: the step is taken again shorter).
    pub burst: u64,
    /// Longest heat step in which joints may break (s): a longer one that breaks any is taken
    /// again at half its length, which finds the time of a crack's onset by bisection.
    pub breakage_step: Option<f64>,
}

/// What the controller did, for the summary.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StepLog {
    pub accepted: u64,
    /// Steps taken again shorter because their error estimate exceeded the tolerance.
    pub rejected: u64,
    /// Steps accepted at `min_step` with an estimate above the tolerance (warned).
    pub at_minimum: u64,
    /// Steps taken again shorter because their equilibrium broke more than `burst` joints
    /// or broke joints in a step longer than `breakage_step`.
    pub burst_cuts: u64,
    /// Bursts accepted as unstable growth (a shorter step broke as many joints).
    #[serde(default)]
    pub unstable_bursts: u64,
    /// Largest error estimate of an accepted step (K).
    pub max_error: f64,
    pub smallest: f64,
    pub largest: f64,
    /// Every accepted step: [end time, step] (s).
    pub steps: Vec<[f64; 2]>,
}

impl StepLog {
    /// The counts and extremes without the list of steps.
    fn clone_counts(&self) -> StepLog {
        StepLog {
            steps: Vec::new(),
            ..*self
        }
    }
}

/// Outcome of judging a step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Verdict {
    Accept,
    /// Take the step again with the controller's (shorter) step.
    Retry,
}

/// Largest growth and shrink of the step from one step to the next, and the safety factor.
const GROW: f64 = 2.0;
const SHRINK: f64 = 0.2;
const SAFETY: f64 = 0.9;
/// Proposed growth below this keeps the step (no new matrix for a small change).
const KEEP_BELOW: f64 = 1.2;
/// Shorter tries of one heat step after bursts of breakage, at most.
const MAX_BURST_TRIES: u32 = 6;

/// The scheme's local error constant `C` of `C dt^(p+1) y^(p+1)`, and `p + 1`.
fn scheme_constant(theta: f64) -> (f64, usize) {
    if (theta - 0.5).abs() < 1e-12 {
        (1.0 / 12.0, 3)
    } else {
        (0.5, 2)
    }
}

/// Weights of the polynomial through `(times[i], .)` evaluated at `t` (Lagrange).
fn lagrange_weights(times: &[f64], t: f64) -> Vec<f64> {
    (0..times.len())
        .map(|i| {
            (0..times.len())
                .filter(|&k| k != i)
                .map(|k| (t - times[k]) / (times[i] - times[k]))
                .product()
        })
        .collect()
}

/// The local error estimate of a step to `t_new` with result `new`, from the accepted states
/// `history` at `times` (oldest first, `m` of them), over the entries where `free` (prescribed
/// nodes excluded). Max norm, this rank's part.
pub fn local_error(
    theta: f64,
    times: &[f64],
    history: &[Vec<f64>],
    t_new: f64,
    new: &[f64],
    free: &[bool],
) -> f64 {
    let (c, m) = scheme_constant(theta);
    debug_assert_eq!(times.len(), m);
    let w = lagrange_weights(times, t_new);
    let dt = t_new - times[m - 1];
    let pi: f64 = times.iter().map(|&ti| t_new - ti).product();
    let factorial = (1..=m).product::<usize>() as f64;
    let scheme = c * dt.powi(m as i32);
    let scale = scheme / (scheme + pi / factorial);
    let mut worst = 0.0f64;
    for (i, (&v, &f)) in new.iter().zip(free).enumerate() {
        if !f {
            continue;
        }
        let p: f64 = w.iter().zip(history).map(|(wk, h)| wk * h[i]).sum();
        worst = worst.max((v - p).abs());
    }
    worst * scale
}

/// The step controller of one run.
#[derive(Clone, Debug)]
pub struct StepController {
    pub settings: AdaptiveStep,
    theta: f64,
    min_step: f64,
    max_step: f64,
    /// The step the controller proposes next (s).
    pub dt: f64,
    /// Accepted times and states (all local entries), oldest first, at most `m`.
    times: Vec<f64>,
    states: Vec<Vec<f64>>,
    /// Per owned node, the estimates it is still left out of (its operator changed).
    blind: Vec<u8>,
    /// The last try was rejected: the step accepted after it does not grow the next one.
    retried: bool,
    /// Tries of the current step cut short by bursts, and the breakages of the last one.
    burst_tries: u32,
    last_broke: u64,
    pub log: StepLog,
}

impl StepController {
    /// A controller starting at `t0` from `state` (the local temperatures).
    pub fn new(
        settings: AdaptiveStep,
        theta: f64,
        end_time: f64,
        t0: f64,
        state: Vec<f64>,
    ) -> StepController {
        let min_step = settings.min_step.unwrap_or(end_time * 1e-9);
        let max_step = settings.max_step.unwrap_or(f64::INFINITY);
        let dt = settings
            .initial_step
            .unwrap_or(end_time / 1000.0)
            .clamp(min_step, max_step);
        StepController {
            settings,
            theta,
            min_step,
            max_step,
            dt,
            times: vec![t0],
            states: vec![state],
            blind: Vec::new(),
            retried: false,
            burst_tries: 0,
            last_broke: 0,
            log: StepLog {
                smallest: f64::INFINITY,
                ..Default::default()
            },
        }
    }

    /// The newest accepted state (what a rejected step goes back to).
    pub fn last_state(&self) -> &[f64] {
        self.states.last().expect("the controller has a state")
    }

    /// This rank's error estimate of a step to `t_new` with result `new` (owned entries;
    /// `fixed`: the prescribed ones, left out); None while the history is too short.
    pub fn local_estimate(&self, t_new: f64, new: &[f64], fixed: &[bool]) -> Option<f64> {
        let m = scheme_constant(self.theta).1;
        (self.times.len() >= m).then(|| {
            local_error(
                self.theta,
                &self.times[self.times.len() - m..],
                &self.states[self.states.len() - m..],
                t_new,
                new,
                &self.watched(fixed),
            )
        })
    }

    /// Judges a step of length `step` with the global estimate `error` (None: no estimate yet)
    /// and sets the next proposal. `cut`: the step was shortened to meet an output time.
    pub fn judge(&mut self, error: Option<f64>, step: f64, cut: bool) -> Verdict {
        let Some(err) = error else {
            return Verdict::Accept;
        };
        let tol = self.settings.tolerance;
        let m = scheme_constant(self.theta).1 as f64;
        let raw = if err > 0.0 {
            SAFETY * (tol / err).powf(1.0 / m)
        } else {
            f64::INFINITY
        };
        let factor = raw.clamp(SHRINK, GROW);
        let retried = std::mem::take(&mut self.retried);
        if err > tol && step > self.min_step * (1.0 + 1e-9) {
            self.dt = (step * factor).max(self.min_step);
            self.log.rejected += 1;
            self.retried = true;
            return Verdict::Retry;
        }
        if err > tol {
            self.log.at_minimum += 1;
        }
        self.log.max_error = self.log.max_error.max(err);
        // no growth right after a rejection (the estimate just proved optimistic)
        let factor = if retried { factor.min(1.0) } else { factor };
        let proposal = (step * factor).clamp(self.min_step, self.max_step);
        if cut {
            // an output time shortened the step: only shrink, to the step whose error the
            // estimate predicts at the tolerance
            self.dt = self.dt.min((step * raw).max(self.min_step));
        } else if !(1.0..KEEP_BELOW).contains(&factor) {
            self.dt = proposal;
        }
        Verdict::Accept
    }

    /// Records an accepted step ending at `t` with state `state` (the local temperatures).
    pub fn accept(&mut self, t: f64, step: f64, state: Vec<f64>) {
        let m = scheme_constant(self.theta).1;
        self.times.push(t);
        self.states.push(state);
        if self.times.len() > m {
            self.times.remove(0);
            self.states.remove(0);
        }
        self.log.accepted += 1;
        for b in &mut self.blind {
            *b = b.saturating_sub(1);
        }
        self.log.smallest = self.log.smallest.min(step);
        self.log.largest = self.log.largest.max(step);
        self.log.steps.push([t, step]);
    }

    /// After the equilibrium of an accepted heat step of length `step` in which `broke`
    /// joints broke: a step longer than `breakage_step` that broke any asks for the step again
    /// at half its length (not below `breakage_step`), and more than `settings.burst` asks
    /// for it again to `0.5 burst / broke` of it (at least a quarter, not below `min_step`):
    /// returns true, and the caller puts the state before the step back and calls
    /// [`retract`](Self::retract).
    ///
    /// Unstable growth (a crack that runs under a constant load) breaks as many joints in any
    /// shorter step: where a shorter try broke at least 80% of the joints of the one before,
    /// or after `MAX_BURST_TRIES`, the step is accepted (counted in `unstable_bursts`).
    pub fn burst(&mut self, broke: u64, step: f64) -> bool {
        let tries = std::mem::take(&mut self.burst_tries);
        if broke == 0 || step <= self.min_step * (1.0 + 1e-9) {
            return false;
        }
        if let Some(b) = self.settings.breakage_step {
            if step > b * (1.0 + 1e-9) {
                // bisection towards the onset of the breakage
                self.dt = (0.5 * step).max(b).max(self.min_step);
                self.log.burst_cuts += 1;
                self.retried = true;
                return true;
            }
            // breaking goes on: the next step no longer than twice the breakage step
            self.dt = self.dt.min(2.0 * b);
        }
        if broke <= self.settings.burst {
            return false;
        }
        if tries >= MAX_BURST_TRIES || (tries > 0 && 5 * broke >= 4 * self.last_broke) {
            self.log.unstable_bursts += 1;
            return false;
        }
        let f = (0.5 * self.settings.burst as f64 / broke as f64).max(0.25);
        self.dt = (step * f).max(self.min_step);
        self.log.burst_cuts += 1;
        self.retried = true;
        self.burst_tries = tries + 1;
        self.last_broke = broke;
        true
    }

    /// The controller before a step, to [`retract`](Self::retract) it: a copy without the
    /// list of accepted steps (which grows with the run).
    pub fn before_step(&self) -> StepController {
        StepController {
            settings: self.settings,
            theta: self.theta,
            min_step: self.min_step,
            max_step: self.max_step,
            dt: self.dt,
            times: self.times.clone(),
            states: self.states.clone(),
            blind: self.blind.clone(),
            retried: self.retried,
            burst_tries: self.burst_tries,
            last_broke: self.last_broke,
            log: StepLog {
                steps: Vec::new(),
                ..self.log.clone_counts()
            },
        }
    }

    /// Takes back the newest accepted step (its equilibrium broke too many joints); the
    /// controller's state from before it is `before` ([`before_step`](Self::before_step)); the
    /// log keeps the counts and the proposal of this one.
    pub fn retract(&mut self, before: StepController) {
        let (dt, mut log) = (self.dt, std::mem::take(&mut self.log));
        let (tries, last) = (self.burst_tries, self.last_broke);
        *self = before;
        (self.burst_tries, self.last_broke) = (tries, last);
        self.dt = dt;
        self.retried = true;
        log.steps.pop();
        self.log = StepLog {
            accepted: log.accepted - 1,
            smallest: self.log.smallest,
            largest: self.log.largest,
            ..log
        };
    }

    /// Leaves the owned nodes `changed` (their operator changed) out of the next `m - 1`
    /// estimates.
    pub fn note_changes(&mut self, changed: &[bool]) {
        let m = scheme_constant(self.theta).1 as u8;
        self.blind.resize(changed.len(), 0);
        for (b, &c) in self.blind.iter_mut().zip(changed) {
            if c {
                *b = m - 1;
            }
        }
    }

    /// The nodes an estimate looks at: not `fixed` and not left out.
    fn watched(&self, fixed: &[bool]) -> Vec<bool> {
        fixed
            .iter()
            .enumerate()
            .map(|(i, &f)| !f && self.blind.get(i).is_none_or(|&b| b == 0))
            .collect()
    }

    /// Keeps only the newest state (a new thermal topology under the history).
    pub fn restart_history(&mut self) {
        let n = self.times.len();
        self.times.drain(..n - 1);
        self.states.drain(..n - 1);
        self.blind.clear();
    }

    /// The nodes left out of estimates and for how many more, as a local node vector (for a
    /// checkpoint), and back.
    pub fn blind_values(&self, n_local: usize) -> Vec<f64> {
        let mut v = vec![0.0; n_local];
        for (x, &b) in v.iter_mut().zip(&self.blind) {
            *x = f64::from(b);
        }
        v
    }
    pub fn set_blind(&mut self, values: &[f64], n_owned: usize) {
        self.blind = values[..n_owned].iter().map(|&x| x as u8).collect();
    }

    /// The stored states mapped onto a new numbering (a thermal rebuild after breakage).
    pub fn remap(&mut self, mut map: impl FnMut(&[f64]) -> Vec<f64>) {
        for s in &mut self.states {
            *s = map(s);
        }
    }

    /// The history as (times, states), for a checkpoint.
    pub fn history(&self) -> (&[f64], &[Vec<f64>]) {
        (&self.times, &self.states)
    }

    /// Puts a checkpoint's history, step and log back.
    pub fn restore(&mut self, times: Vec<f64>, states: Vec<Vec<f64>>, dt: f64, log: StepLog) {
        self.times = times;
        self.states = states;
        self.dt = dt;
        self.log = log;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The estimate of one step of y' = -y from exact history equals the true local error to
    /// leading order, for both schemes and unequal steps.
    #[test]
    fn estimate_matches_the_true_local_error_on_a_decay() {
        let y = |t: f64| (-t).exp();
        for (theta, hist) in [(1.0, vec![0.0, 0.07]), (0.5, vec![0.0, 0.05, 0.09])] {
            let tn = *hist.last().unwrap();
            for dt in [0.02, 0.01] {
                // one theta step from the exact y(tn)
                let yn = y(tn);
                let step = yn * (1.0 - (1.0 - theta) * dt) / (1.0 + theta * dt);
                let truth = (step - y(tn + dt)).abs();
                let states: Vec<Vec<f64>> = hist.iter().map(|&t| vec![y(t)]).collect();
                let est = local_error(theta, &hist, &states, tn + dt, &[step], &[true]);
                let ratio = est / truth;
                assert!(
                    (0.8..1.25).contains(&ratio),
                    "theta {theta}, dt {dt}: estimate {est:e}, true {truth:e}"
                );
            }
        }
    }

    #[test]
    fn breakage_in_a_long_step_bisects_towards_the_onset() {
        let s = AdaptiveStep {
            tolerance: 0.1,
            initial_step: Some(8.0),
            min_step: None,
            max_step: None,
            burst: 10,
            breakage_step: Some(0.5),
        };
        let mut c = StepController::new(s, 1.0, 100.0, 0.0, vec![0.0]);
        assert!(c.burst(1, 8.0));
        assert_eq!(c.dt, 4.0);
        assert!(c.burst(1, 0.7));
        assert_eq!(c.dt, 0.5);
        // at the breakage step one break is accepted, and the next step stays short
        c.dt = 3.0;
        assert!(!c.burst(1, 0.5));
        assert_eq!(c.dt, 1.0);
        assert!(!c.burst(0, 8.0));
    }

    #[test]
    fn prescribed_entries_are_left_out() {
        let e = local_error(
            1.0,
            &[0.0, 1.0],
            &[vec![0.0, 0.0], vec![1.0, 1.0]],
            2.0,
            &[2.0, 9.0],
            &[true, false],
        );
        assert!(e.abs() < 1e-15, "{e}");
    }

    #[test]
    fn a_large_error_is_retried_shorter_and_a_small_one_grows_the_step() {
        let s = AdaptiveStep {
            tolerance: 0.1,
            initial_step: Some(1.0),
            min_step: Some(0.01),
            max_step: Some(3.0),
            burst: 10,
            breakage_step: None,
        };
        let mut c = StepController::new(s, 1.0, 100.0, 0.0, vec![0.0]);
        assert_eq!(c.judge(None, 1.0, false), Verdict::Accept);
        assert_eq!(c.dt, 1.0);
        // error 4x the tolerance at order 2: retry at 0.9 / 2 of the step
        assert_eq!(c.judge(Some(0.4), 1.0, false), Verdict::Retry);
        assert!((c.dt - 0.45).abs() < 1e-12, "{}", c.dt);
        assert_eq!(c.log.rejected, 1);
        // the step accepted right after does not grow the next one
        assert_eq!(c.judge(Some(0.05), 0.45, false), Verdict::Accept);
        assert!((c.dt - 0.45).abs() < 1e-12, "{}", c.dt);
        // a tiny error doubles, capped by max_step
        c.dt = 2.0;
        assert_eq!(c.judge(Some(1e-9), 2.0, false), Verdict::Accept);
        assert_eq!(c.dt, 3.0);
        // within [1, 1.2) of growth the step is kept
        c.dt = 1.0;
        let err = 0.1 * (0.9f64 / 1.1).powi(2);
        assert_eq!(c.judge(Some(err), 1.0, false), Verdict::Accept);
        assert_eq!(c.dt, 1.0);
        // at the minimum step an excess is accepted and counted
        assert_eq!(c.judge(Some(1.0), 0.01, false), Verdict::Accept);
        assert_eq!(c.log.at_minimum, 1);
        // a short step cut at an output time with a small error keeps the step
        c.dt = 1.0;
        assert_eq!(c.judge(Some(1e-6), 0.01, true), Verdict::Accept);
        assert_eq!(c.dt, 1.0);
        // a burst of 40 breakages with threshold 10 asks for a quarter of the step again; the
        // retracted step leaves the history as before it
        c.dt = 1.0;
        let before = c.before_step();
        c.accept(5.0, 1.0, vec![7.0]);
        assert!(c.burst(40, 1.0));
        c.retract(before);
        assert_eq!(c.dt, 0.25);
        assert_eq!(c.last_state(), &[0.0]);
        assert_eq!(c.log.burst_cuts, 1);
        assert!(c.log.steps.is_empty());
        assert!(!c.burst(10, 0.25));
        // the shorter try broke 35 of 40 again: unstable growth, accepted
        let before = c.before_step();
        c.accept(5.25, 0.25, vec![7.0]);
        assert!(c.burst(40, 0.25));
        c.retract(before);
        assert!(!c.burst(35, c.dt));
        assert_eq!(c.log.unstable_bursts, 1);
        assert!(!c.burst(40, 0.01));
    }
}

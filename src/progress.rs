//! Run progress on rank 0: a progress bar from the first step when stderr is a terminal, and
//! otherwise (batch logs, `2> file`, Slurm) one line every 10 % of the simulated time or every
//! 60 s of wall time, whichever comes first, with the time, the step and, when mechanics
//! runs, the crack events so far. Silenced by `--quiet`.
//!
//! [`Progress::tick`] is collective in line mode (the ranks agree on when a line is due and sum
//! the crack events for it) and must be called after every step on every rank; the bar and the
//! silent mode communicate nothing.

use crate::comm::Comm;
use std::io::IsTerminal;
use std::time::{Duration, Instant};

/// A line at least this often in a batch log.
pub const LINE_WALL: Duration = Duration::from_secs(60);
/// A line at every multiple of this fraction of the end time.
pub const LINE_FRACTION: f64 = 0.1;
/// Steps between two agreements on the wall clock (line mode; 1 collective flag each).
const WALL_CHECK_STEPS: u64 = 16;

enum Mode {
    Silent,
    Bar(indicatif::ProgressBar),
    Lines {
        start: Instant,
        last: Instant,
        /// The next multiple of [`LINE_FRACTION`] of the end time that prints a line.
        next_mark: u32,
    },
}

/// The progress display of one run (see the module documentation).
pub struct Progress {
    mode: Mode,
    end_time: f64,
    steps_since_check: u64,
    /// Steps between two agreements on the wall clock.
    wall_check_steps: u64,
}

impl Progress {
    /// Collective when `wanted`: rank 0 tells the others whether its stderr is a terminal.
    /// `end_time`: the simulated end; `n_steps`: the estimated number of steps (the bar's
    /// length; 0 where unknown).
    pub fn new(comm: &Comm, wanted: bool, end_time: f64, n_steps: u64) -> Progress {
        Self::with_terminal(
            comm,
            wanted,
            end_time,
            n_steps,
            std::io::stderr().is_terminal(),
        )
    }

    /// [`new`](Self::new) with rank 0's terminal status given (tests).
    pub fn with_terminal(
        comm: &Comm,
        wanted: bool,
        end_time: f64,
        n_steps: u64,
        terminal: bool,
    ) -> Progress {
        let mode = if !wanted {
            Mode::Silent
        } else if comm.any(comm.is_root() && terminal) {
            match comm.is_root() {
                true => Mode::Bar(bar(n_steps)),
                false => Mode::Silent,
            }
        } else {
            let now = Instant::now();
            Mode::Lines {
                start: now,
                last: now,
                next_mark: 1,
            }
        };
        Progress {
            mode,
            end_time,
            steps_since_check: 0,
            wall_check_steps: WALL_CHECK_STEPS,
        }
    }

    /// Agree on the wall clock every `steps` steps instead of every 16: 1 where a step is
    /// long and collective anyway (a quasi-static equilibrium), so that a run whose steps take
    /// minutes still prints a line every 60 s or so.
    pub fn with_wall_check_every(mut self, steps: u64) -> Progress {
        self.wall_check_steps = steps.max(1);
        self
    }

    /// After step `step` (counted from 1) that reached `time`. `local_cracks`: the crack
    /// events of this rank so far (`None` without mechanics). Collective in line mode.
    /// Returns whether a line was due (printed by rank 0).
    pub fn tick(&mut self, comm: &Comm, time: f64, step: u64, local_cracks: Option<u64>) -> bool {
        let end = self.end_time;
        self.steps_since_check += 1;
        let check_wall = self.steps_since_check >= self.wall_check_steps;
        match &mut self.mode {
            Mode::Silent => false,
            Mode::Bar(b) => {
                b.inc(1);
                false
            }
            Mode::Lines {
                start,
                last,
                next_mark,
            } => {
                // the time is the same on every rank: the marks need no communication
                let mut due = false;
                while *next_mark <= 10
                    && time >= end * LINE_FRACTION * f64::from(*next_mark) * (1.0 - 1e-12)
                {
                    *next_mark += 1;
                    due = true;
                }
                if !due && check_wall {
                    self.steps_since_check = 0;
                    due = comm.any(comm.is_root() && last.elapsed() >= LINE_WALL);
                }
                if !due {
                    return false;
                }
                let cracks = local_cracks.map(|c| comm.sum_u64(c));
                *last = Instant::now();
                if comm.is_root() {
                    eprintln!(
                        "{}",
                        line(time, end, step, cracks, start.elapsed().as_secs_f64())
                    );
                }
                true
            }
        }
    }

    /// Removes the bar (the lines stay).
    pub fn finish(self) {
        if let Mode::Bar(b) = self.mode {
            b.finish_and_clear();
        }
    }
}

fn bar(n: u64) -> indicatif::ProgressBar {
    let b = indicatif::ProgressBar::new(n);
    b.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} steps  {elapsed} < {eta}")
            .expect("progress template"),
    );
    // drawn from the first step on (a short run is shown too)
    b.tick();
    b
}

/// One progress line: `progress: 30% t = 3.000e2 s of 1.000e3 s, step 120, 4 crack events,
/// 12 s elapsed`.
pub fn line(time: f64, end: f64, step: u64, cracks: Option<u64>, elapsed_s: f64) -> String {
    // rounded down: 100 % only at the end
    let pct = if end > 0.0 {
        (100.0 * time / end).floor()
    } else {
        100.0
    };
    let cracks = cracks
        .map(|c| format!(", {c} crack event{}", if c == 1 { "" } else { "s" }))
        .unwrap_or_default();
    format!(
        "progress: {pct:3.0}% t = {time:.3e} s of {end:.3e} s, step {step}{cracks}, \
         {elapsed_s:.0} s elapsed"
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Off a terminal: one line at each tenth of the end time, also with steps that do not
    /// land on the marks; none when not wanted.
    #[test]
    fn lines_at_every_tenth() {
        let comm = Comm::Serial;
        for dt in [0.1, 0.7, 3.0] {
            let mut p = Progress::with_terminal(&comm, true, 100.0, 0, false);
            let (mut t, mut k, mut lines) = (0.0, 0, 0);
            while t < 100.0 {
                t = f64::min(t + dt, 100.0);
                k += 1;
                lines += usize::from(p.tick(&comm, t, k, Some(0)));
            }
            assert_eq!(lines, 10, "dt {dt}");
            p.finish();
        }
        let mut quiet = Progress::with_terminal(&comm, false, 100.0, 0, false);
        assert!(!(1..=1000).any(|k| quiet.tick(&comm, 0.1 * k as f64, k, None)));
    }

    #[test]
    fn line_text() {
        assert_eq!(
            line(30.0, 100.0, 12, Some(1), 4.2),
            "progress:  30% t = 3.000e1 s of 1.000e2 s, step 12, 1 crack event, 4 s elapsed"
        );
        assert_eq!(
            line(100.0, 100.0, 40, None, 61.0),
            "progress: 100% t = 1.000e2 s of 1.000e2 s, step 40, 61 s elapsed"
        );
        assert!(line(99.8, 100.0, 39, None, 1.0).starts_with("progress:  99% "));
    }
}

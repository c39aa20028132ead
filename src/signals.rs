//! Stop requests from the batch system. SIGTERM (a Slurm time limit, `scancel`), SIGINT
//! (Ctrl-C) and SIGUSR1 (what a batch script forwards to `mpirun` ahead of the limit) only set
//! a flag here; the time loops poll it between steps, all ranks agree on it in one
//! all-reduce, write a checkpoint and close their outputs, and the run exits with
//! [`EXIT_INTERRUPTED`]. A second stop signal while stopping ends the process at once (exit
//! status 1), as a user pressing Ctrl-C twice expects. Only runs that can checkpoint install
//! the handlers; every other command keeps the default (a signal ends it).

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, OnceLock};

/// Exit status of a run stopped by a signal after writing its checkpoint and outputs
/// (`EX_TEMPFAIL` of sysexits.h: try again, with `--restart`).
pub const EXIT_INTERRUPTED: i32 = 75;

/// The signals that ask a run to stop.
pub const STOP_SIGNALS: [i32; 3] = [
    signal_hook::consts::SIGTERM,
    signal_hook::consts::SIGINT,
    signal_hook::consts::SIGUSR1,
];

static FLAG: OnceLock<Arc<AtomicUsize>> = OnceLock::new();

/// Installs the handlers (once per process; later calls do nothing).
pub fn install() -> Result<(), String> {
    if FLAG.get().is_some() {
        return Ok(());
    }
    let flag = Arc::new(AtomicUsize::new(0));
    let stopping = Arc::new(AtomicBool::new(false));
    for s in STOP_SIGNALS {
        let err = |e: std::io::Error| format!("cannot install the handler of signal {s}: {e}");
        // order matters: the shutdown check sees the flag of an earlier signal only
        signal_hook::flag::register_conditional_shutdown(s, 1, Arc::clone(&stopping))
            .map_err(err)?;
        signal_hook::flag::register(s, Arc::clone(&stopping)).map_err(err)?;
        signal_hook::flag::register_usize(s, Arc::clone(&flag), s as usize).map_err(err)?;
    }
    let _ = FLAG.set(flag);
    Ok(())
}

/// The last stop signal received by this process, if any (a local answer: the loops agree
/// on it across ranks).
pub fn requested() -> Option<i32> {
    match FLAG.get().map(|f| f.load(Ordering::Relaxed)) {
        Some(0) | None => None,
        Some(s) => Some(s as i32),
    }
}

/// The name of a stop signal, for messages.
pub fn name(signal: i32) -> &'static str {
    match signal {
        s if s == signal_hook::consts::SIGTERM => "SIGTERM",
        s if s == signal_hook::consts::SIGINT => "SIGINT",
        s if s == signal_hook::consts::SIGUSR1 => "SIGUSR1",
        _ => "a signal",
    }
}

//! A process-wide tally of the steps that finished runs took (heat steps and explicit
//! mechanical steps), which `fdemtm study` reads around each point: a verification driver may
//! make several runs, and their summaries stay inside it.

use std::sync::atomic::{AtomicU64, Ordering};

static HEAT_STEPS: AtomicU64 = AtomicU64::new(0);
static EXPLICIT_STEPS: AtomicU64 = AtomicU64::new(0);

/// Adds a finished run's steps.
pub(super) fn record(heat_steps: u64, explicit_steps: u64) {
    HEAT_STEPS.fetch_add(heat_steps, Ordering::Relaxed);
    EXPLICIT_STEPS.fetch_add(explicit_steps, Ordering::Relaxed);
}

/// `[heat steps, explicit mechanical steps]` of all runs finished so far in this process.
pub fn steps_so_far() -> [u64; 2] {
    [
        HEAT_STEPS.load(Ordering::Relaxed),
        EXPLICIT_STEPS.load(Ordering::Relaxed),
    ]
}

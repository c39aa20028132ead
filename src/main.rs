//! The `fdemtm` binary: parses the command line, initialises MPI once (a run without mpirun is
//! one rank), sets the rayon threads, runs the command and turns errors into one clear message
//! (once over the ranks, see `fdemtm::report`) and a non-zero exit.

use clap::Parser;
use fdemtm::comm::Comm;
use mpi::traits::Communicator;

mod cli;
mod commands;
mod run_outputs;

fn main() {
    let args = cli::Cli::parse();
    // the main thread is the pool's thread 0: a parallel loop called from it runs there and
    // on the other threads, with no hand-off to a worker and back (on one thread it runs
    // inline: that hand-off cost ~80 us per loop, a quarter of a 10^4-triangle step)
    let mut pool = rayon::ThreadPoolBuilder::new().use_current_thread();
    if let Some(n) = args.threads {
        pool = pool.num_threads(n);
    }
    if let Err(e) = pool.build_global() {
        match args.threads {
            Some(n) => eprintln!("error: --threads {n}: {e}"),
            None => eprintln!("error: the thread pool: {e}"),
        }
        std::process::exit(2);
    }
    let code = {
        let Some(universe) = mpi::initialize() else {
            eprintln!("error: MPI could not be initialised");
            std::process::exit(2);
        };
        // failing ranks meet on a communicator of their own to print their errors once
        let errors = universe.world().duplicate();
        let comm = Comm::Mpi(universe.world());
        let result = commands::dispatch(&comm, &args.command);
        // PETSc (if a solve started it) ends before the universe finalises MPI
        fdemtm::solve::finalize();
        // every HDF5 handle is dropped inside dispatch, before the universe finalises MPI
        match result {
            Ok(code) => code,
            Err(msg) => match fdemtm::report::report(&errors, &msg) {
                fdemtm::report::Reported::Done => 1,
                // a collective is pending on `errors`: MPI cannot finalise
                fdemtm::report::Reported::Alone => std::process::exit(1),
            },
        }
    };
    std::process::exit(code);
}

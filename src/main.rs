//! The `fdemtm` binary: parses the command line, initialises MPI once (a run without mpirun is
//! one rank), sets the rayon threads, runs the command and turns errors into one clear message
//! and a non-zero exit.

use clap::Parser;
use fdemtm::comm::Comm;

mod cli;
mod commands;

fn main() {
    let args = cli::Cli::parse();
    if let Some(n) = args.threads {
        if let Err(e) = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
        {
            eprintln!("error: --threads {n}: {e}");
            std::process::exit(2);
        }
    }
    let code = {
        let Some(universe) = mpi::initialize() else {
            eprintln!("error: MPI could not be initialised");
            std::process::exit(2);
        };
        let comm = Comm::Mpi(universe.world());
        let result = commands::dispatch(&comm, &args.command);
        // PETSc (if a solve started it) ends before the universe finalises MPI
        fdemtm::solve::finalize();
        // every HDF5 handle is dropped inside dispatch, before the universe finalises MPI
        match result {
            Ok(code) => code,
            Err(msg) => {
                // collective failures (every rank has rank 0's message) are printed once
                let collective =
                    msg.starts_with("rank 0 failed") || msg.starts_with("stopped at t = ");
                if comm.is_root() || !collective {
                    if comm.size() > 1 && !comm.is_root() {
                        eprintln!("error (rank {}): {msg}", comm.rank());
                    } else {
                        eprintln!("error: {msg}");
                    }
                }
                1
            }
        }
    };
    std::process::exit(code);
}

//! io_smoke: end-to-end check of the parallel output layer (`fdemtm::io`). Builds a strip of
//! `M` squares split into `2M` triangles (3 private nodes each), distributes the triangles over
//! the ranks in a non-contiguous pattern, writes the mesh and `--steps` steps of a node scalar
//! (`T = x + t`), a node vector (`u = (t x, -t y)`) and a cell scalar (`damage = t x_c`), and
//! finishes the file (HDF5 + XDMF). Optionally plots a profile and times the writes.
//!
//! ```text
//! io_smoke <out.h5> [--squares M] [--steps K] [--owner mixed|cyclic|blocks|skip-last]
//!          [--strategy auto|direct|redistribute] [--plot] [--time] [--fail-step K]
//!          [--broken-partition]
//! mpirun -np 2 target/debug/io_smoke out/np2.h5   (a check that parallel HDF5 works on a cluster)
//! ```
//!
//! `--broken-partition`: the last rank claims triangle 0 instead of its own first one (same
//! total): `create` must fail on every rank.
//! `--fail-step K`: at step K the last rank passes a node field one value short; every rank
//! must then fail (no hang) and neither the final files nor the temporary file may remain.
//!
//! Exit status 1 on any error or when a dataset write was not performed collectively.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use fdemtm::io::{plot_profiles, FieldWriter, Series, WriteStrategy};
use mpi::collective::SystemOperation;
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;

struct Args {
    out: PathBuf,
    squares: u64,
    steps: usize,
    owner: String,
    strategy: WriteStrategy,
    plot: bool,
    time: bool,
    /// Step at which the last rank passes a truncated field (error-path test).
    fail_step: Option<usize>,
    /// The last rank claims triangle 0 instead of its own first triangle.
    broken_partition: bool,
}

fn parse() -> Result<Args, String> {
    let mut it = std::env::args().skip(1);
    let mut a = Args {
        out: PathBuf::new(),
        squares: 50,
        steps: 3,
        owner: "mixed".into(),
        strategy: WriteStrategy::Auto,
        plot: false,
        time: false,
        fail_step: None,
        broken_partition: false,
    };
    let mut out = None;
    while let Some(arg) = it.next() {
        let mut val = |name: &str| it.next().ok_or(format!("{name} needs a value"));
        match arg.as_str() {
            "--squares" => a.squares = val("--squares")?.parse().map_err(|e| format!("{e}"))?,
            "--steps" => a.steps = val("--steps")?.parse().map_err(|e| format!("{e}"))?,
            "--owner" => a.owner = val("--owner")?,
            "--strategy" => {
                a.strategy = match val("--strategy")?.as_str() {
                    "auto" => WriteStrategy::Auto,
                    "direct" => WriteStrategy::Direct,
                    "redistribute" => WriteStrategy::Redistribute,
                    s => return Err(format!("unknown strategy {s}")),
                }
            }
            "--fail-step" => {
                a.fail_step = Some(val("--fail-step")?.parse().map_err(|e| format!("{e}"))?)
            }
            "--broken-partition" => a.broken_partition = true,
            "--plot" => a.plot = true,
            "--time" => a.time = true,
            s if !s.starts_with("--") && out.is_none() => out = Some(PathBuf::from(s)),
            s => return Err(format!("unknown argument {s}")),
        }
    }
    a.out = out.ok_or("usage: io_smoke <out.h5> [--squares M] [--steps K] [--owner mixed|cyclic|blocks|skip-last] [--strategy auto|direct|redistribute] [--plot] [--time] [--fail-step K] [--broken-partition]")?;
    Ok(a)
}

/// The rank owning triangle `t` of `n` under the chosen pattern.
fn owner(mode: &str, t: u64, n_tri: u64, size: u64) -> Result<u64, String> {
    Ok(match mode {
        "mixed" => (t / 3 + t / 7) % size,
        "cyclic" => t % size,
        "blocks" => t * size / n_tri,
        "skip-last" => t % (size - 1).max(1),
        m => return Err(format!("unknown owner pattern {m}")),
    })
}

/// The 3 vertices of triangle `t` of the strip (unit squares).
fn vertices(t: u64) -> [[f64; 2]; 3] {
    let i = (t / 2) as f64;
    if t.is_multiple_of(2) {
        [[i, 0.0], [i + 1.0, 0.0], [i + 1.0, 1.0]]
    } else {
        [[i, 0.0], [i + 1.0, 1.0], [i, 1.0]]
    }
}

/// Maximum over ranks of a local duration (seconds).
fn max_time(comm: &SimpleCommunicator, local: f64) -> f64 {
    let mut m = 0.0;
    comm.all_reduce_into(&local, &mut m, SystemOperation::max());
    m
}

fn run(comm: &SimpleCommunicator, a: &Args) -> Result<(), String> {
    let (rank, size) = (comm.rank(), comm.size() as u64);
    let n_tri = 2 * a.squares;
    let mut owned = Vec::new();
    for t in 0..n_tri {
        if owner(&a.owner, t, n_tri, size)? == rank as u64 {
            owned.push(t);
        }
    }
    if a.broken_partition && size > 1 && rank as u64 == size - 1 && !owned.is_empty() {
        // Same total count, but triangle 0 twice and this rank's first triangle never.
        owned.remove(0);
        owned.insert(0, 0);
    }
    let nodes: Vec<[f64; 2]> = owned.iter().flat_map(|&t| vertices(t)).collect();
    let region: Vec<u32> = owned.iter().map(|&t| (t % 3) as u32).collect();

    comm.barrier();
    let t0 = Instant::now();
    let mut w = FieldWriter::create_with(comm, &a.out, n_tri, &owned, &nodes, &region, a.strategy)
        .map_err(|e| e.to_string())?;
    let strategy = w.strategy();
    let t_create = max_time(comm, t0.elapsed().as_secs_f64());

    let mut t_steps = Vec::new();
    for k in 0..a.steps {
        let time = 0.5 * k as f64;
        let mut temp: Vec<f64> = nodes.iter().map(|p| p[0] + time).collect();
        if a.fail_step == Some(k) && rank as u64 == size - 1 {
            temp.pop();
        }
        let disp: Vec<[f64; 2]> = nodes.iter().map(|p| [time * p[0], -time * p[1]]).collect();
        let damage: Vec<f64> = owned
            .iter()
            .map(|&t| {
                let v = vertices(t);
                time * (v[0][0] + v[1][0] + v[2][0]) / 3.0
            })
            .collect();
        comm.barrier();
        let t1 = Instant::now();
        w.write_step(
            time,
            &[("T", &temp)],
            &[("damage", &damage)],
            &[("u", &disp)],
        )
        .map_err(|e| e.to_string())?;
        t_steps.push(max_time(comm, t1.elapsed().as_secs_f64()));
    }
    let stats = w.io_mode_stats();
    comm.barrier();
    let t2 = Instant::now();
    let xdmf = w.finish().map_err(|e| e.to_string())?;
    let t_finish = max_time(comm, t2.elapsed().as_secs_f64());

    let mut n_coll = [0u64; 2];
    comm.all_reduce_into(
        &[stats.writes, stats.collective][..],
        &mut n_coll[..],
        SystemOperation::sum(),
    );
    if rank == 0 {
        println!(
            "io_smoke: {} ranks, {n_tri} triangles ({} nodes), {} steps, owner={}, {:?}: wrote {} and {}",
            size,
            3 * n_tri,
            a.steps,
            a.owner,
            strategy,
            a.out.display(),
            xdmf.display()
        );
        println!(
            "io_smoke: dataset writes (all ranks): {} of {} collective",
            n_coll[1], n_coll[0]
        );
    }
    println!(
        "io_smoke: rank {rank} owns {} triangles; last no-collective cause {:#x}",
        owned.len(),
        stats.last_no_collective_cause
    );
    if a.time && rank == 0 {
        // Bytes per step: node scalar 3N f64 + node vector 6N f64 + cell N f64.
        let step_mb = (n_tri * (3 + 6 + 1) * 8) as f64 / 1e6;
        let mesh_mb = (n_tri * (6 * 8 + 3 * 8 + 4)) as f64 / 1e6;
        println!(
            "io_smoke: create+mesh {t_create:.3} s ({mesh_mb:.1} MB, {:.0} MB/s)",
            mesh_mb / t_create
        );
        for (k, t) in t_steps.iter().enumerate() {
            println!(
                "io_smoke: step {k} {t:.3} s ({step_mb:.1} MB, {:.0} MB/s)",
                step_mb / t
            );
        }
        println!("io_smoke: finish {t_finish:.3} s");
    }
    if a.plot && rank == 0 && a.steps > 0 {
        let time = 0.5 * (a.steps - 1) as f64;
        let m = a.squares as f64;
        let computed: Vec<(f64, f64)> = (0..=a.squares.min(40))
            .map(|i| {
                let x = i as f64 * m / a.squares.min(40) as f64;
                (x, x + time)
            })
            .collect();
        let analytic = vec![(0.0, time), (m, m + time)];
        let png = plot_path(&a.out);
        plot_profiles(
            &png,
            &format!("io_smoke: T along the strip at t = {time}"),
            "x [m]",
            "T [K]",
            &[
                Series::markers("computed", computed),
                Series::line("analytic T = x + t", analytic),
            ],
        )
        .map_err(|e| e.to_string())?;
        println!("io_smoke: plot {}", png.display());
    }
    if n_coll[1] != n_coll[0] {
        return Err(format!(
            "only {} of {} dataset writes were collective",
            n_coll[1], n_coll[0]
        ));
    }
    Ok(())
}

fn plot_path(h5: &Path) -> PathBuf {
    let stem = h5.file_stem().unwrap_or_default().to_string_lossy();
    h5.with_file_name(format!("{stem}_profile.png"))
}

fn main() -> ExitCode {
    let args = match parse() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("io_smoke: {e}");
            return ExitCode::from(2);
        }
    };
    let universe = mpi::initialize().expect("MPI initialisation");
    let world = universe.world();
    // The writer lives inside `run`: it is finished or dropped before MPI finalises.
    let result = run(&world, &args);
    let code = match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("io_smoke: rank {}: {e}", world.rank());
            // Output errors are collective (every rank fails together), so this barrier is
            // safe; it keeps mpirun from killing rank 0 before it removed the temporary file.
            world.barrier();
            ExitCode::FAILURE
        }
    };
    drop(world);
    drop(universe);
    code
}

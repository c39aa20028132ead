//! Command-line interface (clap): `run`, `verify`, `study`, `mesh`, `partition`, `bench`, `convert`. Parsing only;
//! the commands live in `commands.rs`.

use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;

#[derive(Parser, Debug)]
#[command(
    name = "fdemtm",
    version,
    about = "Coupled thermo-mechanical FDEM for thermal cracking of rock (MPI-parallel).\n\
             Run under `mpirun -np N fdemtm ...` for N ranks; without mpirun it is one rank."
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
    /// Rayon threads per rank (default: all cores the rank may use).
    #[arg(long, global = true)]
    pub threads: Option<usize>,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Run a case file: build the mesh, solve, write HDF5/XDMF fields.
    Run(RunArgs),
    /// Run the verification cases and print case, check, value, tolerance, pass.
    Verify(VerifyArgs),
    /// Run the sweep a case declares in its [study] table (every point timed, its error read
    /// from the case's verification checks); write the table as JSON and the chart of error
    /// against wall time (one series per method, the Pareto front, the default ringed) as PNG.
    Study(StudyArgs),
    /// Build a case's mesh and report its quality; optionally write it (HDF5/XDMF).
    Mesh(MeshArgs),
    /// Partition a case's mesh into N parts and report sizes, cut joints, neighbours.
    Partition(PartitionArgs),
    /// Measure the heat step's throughput on a generated mesh.
    Bench(BenchArgs),
    /// Convert a finished field file (`OUT.h5`) to VTK: one `.vtu` per output step, a `.pvd`
    /// collection, and the crack events as lines (`_cracks.vtp`).
    Convert(ConvertArgs),
}

#[derive(Args, Debug)]
pub struct ConvertArgs {
    /// The field file a run wrote (`<output>/<prefix>.h5`).
    pub fields: PathBuf,
    /// Where to write (default: beside the field file).
    #[arg(long)]
    pub output_dir: Option<PathBuf>,
}

#[derive(Args, Debug)]
pub struct RunArgs {
    /// The case file (TOML).
    pub case: PathBuf,
    /// Output directory (overrides the case's output.directory).
    #[arg(long)]
    pub output_dir: Option<PathBuf>,
    /// Partition file (one part id per triangle) instead of METIS.
    #[arg(long)]
    pub partition: Option<PathBuf>,
    /// Hide the progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Also write the run's machine-readable summary (counts, convergence, seconds per phase),
    /// always written to `<output>/<prefix>_summary.json`, to this JSON file.
    #[arg(long)]
    pub summary_json: Option<PathBuf>,
    /// Skip the PNG plots a run leaves beside its outputs (crack pattern, crack events against
    /// time and temperature, rose diagram of crack orientations).
    #[arg(long)]
    pub no_plots: bool,
    /// Continue the run from this checkpoint (`<output>/<prefix>.checkpoint.h5`, written
    /// every `output.checkpoint_interval` or on SIGTERM/SIGINT/SIGUSR1); the case must be the
    /// one that wrote it (its output settings and end time may change). Any rank count.
    #[arg(long)]
    pub restart: Option<PathBuf>,
}

#[derive(Args, Debug)]
pub struct VerifyArgs {
    /// Directory of verification cases.
    #[arg(long, default_value = "cases/verify")]
    pub cases: PathBuf,
    /// Also write the rows as a JSON array to this file.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Write PNG plots of computed against analytic profiles into this directory.
    #[arg(long)]
    pub plots: Option<PathBuf>,
    /// Run only the cases whose name contains this.
    #[arg(long)]
    pub only: Option<String>,
    /// Rewrite the verification tables of this markdown file (the README: between its
    /// `<!-- verification table: GROUP -->` markers) from the rows, with the values the case
    /// files accepted; all cases must run (no --only).
    #[arg(long, conflicts_with = "only")]
    pub write_tables: Option<PathBuf>,
}

#[derive(Args, Debug)]
pub struct StudyArgs {
    /// The case file with a [study] table (TOML).
    #[arg(required_unless_present = "replot")]
    pub case: Option<PathBuf>,
    /// Where the table and the chart go: `<dir>/<case>_study.json` and `.png`.
    #[arg(long, default_value = "out/studies")]
    pub output_dir: PathBuf,
    /// Run only the series whose label contains this.
    #[arg(long)]
    pub only: Option<String>,
    /// Run every point this many times and keep the fastest wall time (short points are noisy).
    #[arg(long, default_value_t = 1)]
    pub repeat: usize,
    /// Draw the chart of a table written before (no runs); the PNG goes beside it.
    #[arg(long, conflicts_with = "case")]
    pub replot: Option<PathBuf>,
}

#[derive(Args, Debug)]
pub struct MeshArgs {
    /// The case file (TOML).
    pub case: PathBuf,
    /// Write the FDEM mesh to this HDF5 file (with an XDMF beside it).
    #[arg(long)]
    pub write: Option<PathBuf>,
}

#[derive(Args, Debug)]
pub struct PartitionArgs {
    /// The case file (TOML).
    pub case: PathBuf,
    /// Number of parts (ranks).
    #[arg(long)]
    pub ranks: u32,
    /// Write the partition to this file (one part id per triangle).
    #[arg(long)]
    pub write: Option<PathBuf>,
}

#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Approximate number of triangles of the benchmark mesh (a unit square).
    #[arg(long, default_value_t = 1_000_000)]
    pub triangles: usize,
    /// Explicit steps to time.
    #[arg(long, default_value_t = 100)]
    pub steps: usize,
    /// Implicit (backward Euler) steps to time.
    #[arg(long, default_value_t = 5)]
    pub implicit_steps: usize,
    /// Write the results as JSON to this file.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Benchmark the coupled mechanical step (heat + CST + joints + integration) instead.
    #[arg(long)]
    pub mechanics: bool,
    /// Benchmark mechanics alone instead (joints on every inner edge, no heat, no contact) on a
    /// structured block of N x N cells, bottom fixed, top pushed down: the peer comparison of
    /// explicit FDEM codes (triangle-steps per second per core, bytes per triangle).
    #[arg(long, conflicts_with_all = ["mechanics", "contact"])]
    pub mechanics_only: bool,
    /// With --mechanics-only: intact joints as ties (`fracture.joints = "adaptive"`).
    #[arg(long, requires = "mechanics_only")]
    pub adaptive: bool,
    /// Benchmark contact instead (detection, pair forces, mechanical step with contact on a
    /// granular and an intact unit square).
    #[arg(long, conflicts_with = "mechanics")]
    pub contact: bool,
    /// Forced candidate rebuilds to time (with --contact).
    #[arg(long, default_value_t = 5)]
    pub rebuilds: usize,
    /// Untimed steps of the granular packing before the timed ones (with --contact).
    #[arg(long, default_value_t = 100)]
    pub settle_steps: usize,
}

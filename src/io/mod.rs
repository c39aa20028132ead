//! Output: parallel HDF5 (MPI-IO, collective) of the mesh and fields ordered by global id, the
//! XDMF index beside it for ParaView/meshio, PNG plots, and atomic (temporary name + rename)
//! file creation. Owns all file output; kernels never write files.
//!
//! This file owns the module list and [`OutputError`], the one error type of all output.

pub mod atomic;
pub mod cracks;
pub mod hdf5_input;
pub mod hdf5_output;
pub mod plot;
pub mod run_files;
pub mod run_plots;
pub mod study_chart;
pub mod units;
pub mod vtu;
pub mod xdmf;

pub use atomic::{
    create_new, remove_if_present, write_bytes_atomic, write_json_atomic, write_new, TempFileGuard,
};
pub use hdf5_input::FieldReader;
pub use hdf5_output::{
    live_path, mesh_xdmf_path_for, xdmf_path_for, FieldWriter, IoModeStats, WriteStrategy,
};
pub use plot::{plot_profiles, Series, SeriesStyle};

use std::path::PathBuf;

/// Every failure of the output layer names the file and what failed.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// A file-system operation (create, write, rename, remove) failed.
    #[error("{path}: {what}: {source}")]
    Io {
        path: PathBuf,
        what: String,
        #[source]
        source: std::io::Error,
    },
    /// An HDF5 library call failed.
    #[error("{path}: HDF5: {what}: {source}")]
    Hdf5 {
        path: PathBuf,
        what: String,
        #[source]
        source: hdf5::Error,
    },
    /// The caller passed inconsistent data (wrong lengths, bad names, unsorted ids, ...).
    #[error("{path}: invalid output request: {what}")]
    Invalid { path: PathBuf, what: String },
    /// Another rank of the communicator failed; this rank stops with it so no rank blocks in
    /// a collective call.
    #[error("{path}: {what} failed on another rank")]
    OtherRank { path: PathBuf, what: String },
    /// Rendering a plot failed (backend or font problem).
    #[error("{path}: plot: {what}")]
    Plot { path: PathBuf, what: String },
}

impl OutputError {
    /// The file the error is about.
    pub fn path(&self) -> &std::path::Path {
        match self {
            OutputError::Io { path, .. }
            | OutputError::Hdf5 { path, .. }
            | OutputError::Invalid { path, .. }
            | OutputError::OtherRank { path, .. }
            | OutputError::Plot { path, .. } => path,
        }
    }
}

//! Parallel HDF5 input (MPI-IO driver, collective transfers): every rank reads the rows of the
//! triangles it owns from per-triangle datasets written by [`super::FieldWriter`] (any writer
//! partition: rows are by global id), and small root tables whole. Used by restarts, which may
//! run on another rank count than the run that wrote the checkpoint.
//!
//! All methods are collective over the communicator given to [`FieldReader::open`]; after
//! each HDF5 operation the ranks agree on its success (as the writer does), so a local failure
//! makes every rank return an error.

use std::path::{Path, PathBuf};

use hdf5::File;
use hdf5_sys::h5d::H5Dread;
use mpi::raw::AsRaw;
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;

use super::hdf5_output::{agree, collective_dxpl, mpio_builder, runs_of, Hid, Native, Shape};
use super::OutputError;

/// An open HDF5 file read by owned triangles.
pub struct FieldReader {
    /// Dropped before the file (declaration order).
    node: Shape,
    cell: Shape,
    node_vec: Shape,
    dxpl: Hid,
    file: File,
    comm: SimpleCommunicator,
    path: PathBuf,
    n_owned: usize,
}

impl FieldReader {
    /// Collective. Opens `path` read-only; `owned_triangles`: this rank's global ids, strictly
    /// increasing. The file's `n_triangles` attribute must be `n_triangles_global`.
    pub fn open(
        comm: &SimpleCommunicator,
        path: &Path,
        n_triangles_global: u64,
        owned_triangles: &[u64],
    ) -> Result<FieldReader, OutputError> {
        let comm = comm.duplicate();
        let raw = comm.as_raw();
        let file = agree_h5(
            &comm,
            path,
            mpio_builder(raw).open(path),
            "opening the file (MPI-IO driver)",
        )?;
        let n: u64 = agree_h5(
            &comm,
            path,
            file.attr("n_triangles").and_then(|a| a.read_scalar()),
            "reading attribute n_triangles",
        )?;
        if n != n_triangles_global {
            return Err(OutputError::Invalid {
                path: path.to_path_buf(),
                what: format!("it has {n} triangles, this run {n_triangles_global}"),
            });
        }
        let runs = runs_of(owned_triangles);
        let shapes = agree_h5(
            &comm,
            path,
            (|| {
                Ok((
                    Shape::per_triangle(n, &runs, 3, None)?,
                    Shape::per_triangle(n, &runs, 1, None)?,
                    Shape::per_triangle(n, &runs, 3, Some(2))?,
                    collective_dxpl()?,
                ))
            })(),
            "creating the dataspaces",
        )?;
        let (node, cell, node_vec, dxpl) = shapes;
        Ok(FieldReader {
            node,
            cell,
            node_vec,
            dxpl,
            file,
            comm,
            path: path.to_path_buf(),
            n_owned: owned_triangles.len(),
        })
    }

    /// Whether dataset `name` exists (the same answer on every rank).
    pub fn has(&self, name: &str) -> bool {
        self.file.link_exists(name)
    }

    /// Collective: the node values (3 per owned triangle, owned order) of `name` [3N].
    pub fn node(&self, name: &str) -> Result<Vec<f64>, OutputError> {
        self.read_rows(name, &self.node, 3 * self.n_owned)
    }

    /// Collective: the cell values (1 per owned triangle) of `name` [N].
    pub fn cell(&self, name: &str) -> Result<Vec<f64>, OutputError> {
        self.read_rows(name, &self.cell, self.n_owned)
    }

    /// Collective: the node vectors (3 per owned triangle) of `name` [3N, 2].
    pub fn node_vectors(&self, name: &str) -> Result<Vec<[f64; 2]>, OutputError> {
        let flat = self.read_rows(name, &self.node_vec, 6 * self.n_owned)?;
        Ok(flat.chunks_exact(2).map(|c| [c[0], c[1]]).collect())
    }

    /// Collective: a whole f64 table on every rank (a root table), flattened.
    pub fn table(&self, name: &str) -> Result<Vec<f64>, OutputError> {
        self.whole(name)
    }

    /// Collective: a whole byte record on every rank (JSON, a case file's text).
    pub fn bytes(&self, name: &str) -> Result<Vec<u8>, OutputError> {
        self.whole(name)
    }

    fn whole<T: Native>(&self, name: &str) -> Result<Vec<T>, OutputError> {
        let r = self.file.dataset(name).and_then(|d| d.read_raw::<T>());
        agree_h5(&self.comm, &self.path, r, &format!("reading /{name}"))
    }

    fn read_rows(&self, name: &str, shape: &Shape, n: usize) -> Result<Vec<f64>, OutputError> {
        let d = agree_h5(
            &self.comm,
            &self.path,
            self.file.dataset(name),
            &format!("opening /{name}"),
        )?;
        let dims: Vec<u64> = d.shape().iter().map(|&x| x as u64).collect();
        if dims != shape.dims {
            return Err(OutputError::Invalid {
                path: self.path.clone(),
                what: format!("/{name} has shape {dims:?}, expected {:?}", shape.dims),
            });
        }
        debug_assert_eq!(shape.n_local, n);
        let mut out = vec![0.0f64; n];
        let (fs, ms, dxpl, dset) = (
            shape.file_space.id,
            shape.mem_space.id,
            self.dxpl.id,
            d.id(),
        );
        let buf = out.as_mut_ptr().cast();
        let r = hdf5::sync::sync(|| unsafe {
            hdf5::h5check(H5Dread(dset, f64::mem_type(), ms, fs, dxpl, buf)).map(|_| ())
        });
        agree_h5(&self.comm, &self.path, r, &format!("reading /{name}"))?;
        Ok(out)
    }
}

/// [`agree`] on an HDF5 result: a local HDF5 error names `path` and `what`.
fn agree_h5<T>(
    comm: &SimpleCommunicator,
    path: &Path,
    r: hdf5::Result<T>,
    what: &str,
) -> Result<T, OutputError> {
    let r = r.map_err(|source| OutputError::Hdf5 {
        path: path.to_path_buf(),
        what: what.to_string(),
        source,
    });
    agree(comm, path, r, what)
}

//! Parallel HDF5 field output (MPI-IO driver, collective transfers) and the XDMF index beside
//! it. Owns the file layout:
//!
//! ```text
//! /mesh/points      f64 [3N, 2]  node coordinates, node 3t+i is vertex i of triangle t
//! /mesh/triangles   i64 [N, 3]   connectivity, row t = [3t, 3t+1, 3t+2] (points never shared)
//! /mesh/region      u32 [N]      region id per triangle
//! /steps/<k>        group, attribute `time` (f64), k = 0, 1, ... in write order
//! /steps/<k>/<name> f64 [3N] (node scalar), [3N, 2] (node vector) or [N] (cell scalar)
//! /time             f64 [n_steps] the step times, written by `finish`
//! ```
//!
//! attributes on `/`: `n_triangles` (u64), `n_steps` (u64, written by `finish`).
//! The connectivity is stored as signed 64-bit integers (XDMF "Int" 8), which every XDMF
//! reader (ParaView's Xdmf3 and legacy readers, meshio) accepts.
//!
//! Every rank writes exactly the rows of the triangles it owns (sorted global ids, any
//! pattern) into the global datasets. The file selection is the union of one hyperslab per
//! contiguous run of owned ids (built once per shape at `create`), the memory side is the
//! rank's contiguous buffer, and `H5Dwrite` runs with a transfer property list set to
//! `H5FD_MPIO_COLLECTIVE`; ranks owning nothing take part with an empty (`H5Sselect_none`)
//! selection. The layout and the content do not depend on the number of ranks.
//!
//! All methods are collective over the communicator given to [`FieldWriter::create`]. After
//! every collective HDF5 operation the ranks agree (one small all-reduce) on success, so a
//! local failure makes every rank return an error instead of leaving the others blocked in
//! the next collective call. The file is written as `<path>.tmp`; [`FieldWriter::finish`]
//! renames it and writes `<path stem>.xdmf`; dropping the writer unfinished removes the
//! temporary file. The writer holds HDF5 handles and a duplicated communicator: it must be
//! finished or dropped (on all ranks) before the MPI `Universe` is dropped.

use std::ffi::c_void;
use std::os::raw::c_int;
use std::path::{Path, PathBuf};

use hdf5::dataset::FillTime;
use hdf5::{Dataset, File, Group};
use hdf5_sys::h5::{herr_t, hsize_t};
use hdf5_sys::h5d::H5Dwrite;
use hdf5_sys::h5i::hid_t;
use hdf5_sys::h5p::{
    H5FD_mpio_xfer_t, H5Pclose, H5Pcreate, H5Pset_dxpl_mpio, H5P_CLS_DATASET_XFER,
};
use hdf5_sys::h5s::{
    H5S_seloper_t, H5Sclose, H5Screate_simple, H5Sget_select_npoints, H5Sselect_hyperslab,
    H5Sselect_none,
};
use hdf5_sys::h5t::{H5T_NATIVE_DOUBLE, H5T_NATIVE_INT64, H5T_NATIVE_UINT32};
use mpi::collective::SystemOperation;
use mpi::raw::AsRaw;
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;

use super::atomic::{temp_path, TempFileGuard};
use super::xdmf::{temporal_xdmf, Center, NumberType, XdmfAttribute, XdmfMesh, XdmfStep};
use super::OutputError;

// Not bound by hdf5-sys 0.12: the parallel library's report of what a transfer really did.
extern "C" {
    fn H5Pget_mpio_actual_io_mode(plist_id: hid_t, actual_io_mode: *mut c_int) -> herr_t;
    fn H5Pget_mpio_no_collective_cause(
        plist_id: hid_t,
        local_no_collective_cause: *mut u32,
        global_no_collective_cause: *mut u32,
    ) -> herr_t;
}

/// `H5D_MPIO_NO_COLLECTIVE`: the transfer fell back to independent I/O.
const H5D_MPIO_NO_COLLECTIVE: c_int = 0;

/// The XDMF file written beside an HDF5 field file: same directory and stem, `.xdmf`.
pub fn xdmf_path_for(h5_path: &Path) -> PathBuf {
    h5_path.with_extension("xdmf")
}

/// What the dataset writes of this writer actually did (from `H5Pget_mpio_actual_io_mode`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct IoModeStats {
    /// Number of `H5Dwrite` calls.
    pub writes: u64,
    /// Of those, how many the library performed collectively.
    pub collective: u64,
    /// `H5Pget_mpio_no_collective_cause` global bit mask of the last non-collective write
    /// (0 when all were collective). Bits: 1 independent requested, 2 datatype conversion,
    /// 4 data transforms, 16 not simple dataspaces, 32 layout, 64 filters.
    pub last_no_collective_cause: u32,
}

/// An HDF5 identifier closed on drop.
struct Hid {
    id: hid_t,
    close: unsafe extern "C" fn(hid_t) -> herr_t,
}

impl Drop for Hid {
    fn drop(&mut self) {
        let (id, close) = (self.id, self.close);
        hdf5::sync::sync(|| unsafe {
            close(id);
        });
    }
}

/// The file dataspace with this rank's selection and the matching memory dataspace for one
/// dataset shape.
struct Shape {
    /// Global dataset dimensions.
    dims: Vec<hsize_t>,
    file_space: Hid,
    mem_space: Hid,
    /// Elements this rank writes (all columns counted).
    n_local: usize,
}

impl Shape {
    /// Rows `rows_per_tri * t .. rows_per_tri * (t + 1)` (all `cols` columns; 1-D when `cols`
    /// is `None`) of every owned triangle `t`, given as runs `(first, count)` of owned ids.
    fn per_triangle(
        n_tri: u64,
        runs: &[(u64, u64)],
        rows_per_tri: u64,
        cols: Option<u64>,
    ) -> hdf5::Result<Shape> {
        let n_rows = rows_per_tri * n_tri;
        let blocks = runs
            .iter()
            .map(|&(a, len)| (rows_per_tri * a, rows_per_tri * len));
        Self::from_blocks(n_rows, cols, blocks)
    }

    /// All rows on one rank (`take_all`), nothing on the others.
    fn root_only(n_rows: u64, cols: Option<u64>, take_all: bool) -> hdf5::Result<Shape> {
        let blocks = take_all.then_some((0, n_rows)).into_iter();
        Self::from_blocks(n_rows, cols, blocks)
    }

    fn from_blocks(
        n_rows: u64,
        cols: Option<u64>,
        blocks: impl Iterator<Item = (u64, u64)>,
    ) -> hdf5::Result<Shape> {
        hdf5::sync::sync(|| unsafe {
            let ncol = cols.unwrap_or(1);
            let dims: Vec<hsize_t> = match cols {
                None => vec![n_rows],
                Some(c) => vec![n_rows, c],
            };
            let rank = dims.len() as c_int;
            let file_space = Hid {
                id: hdf5::h5check(H5Screate_simple(rank, dims.as_ptr(), std::ptr::null()))?,
                close: H5Sclose,
            };
            let mut n_rows_local: u64 = 0;
            let mut first = true;
            for (row, count) in blocks {
                if count == 0 {
                    continue;
                }
                let start = [row, 0];
                let block = [count, ncol];
                let one = [1, 1];
                let op = if first {
                    H5S_seloper_t::H5S_SELECT_SET
                } else {
                    H5S_seloper_t::H5S_SELECT_OR
                };
                hdf5::h5check(H5Sselect_hyperslab(
                    file_space.id,
                    op,
                    start.as_ptr(),
                    std::ptr::null(),
                    one.as_ptr(),
                    block.as_ptr(),
                ))?;
                first = false;
                n_rows_local += count;
            }
            if first {
                hdf5::h5check(H5Sselect_none(file_space.id))?;
            }
            let mem_dims: Vec<hsize_t> = match cols {
                None => vec![n_rows_local],
                Some(c) => vec![n_rows_local, c],
            };
            let mem_space = Hid {
                id: hdf5::h5check(H5Screate_simple(rank, mem_dims.as_ptr(), std::ptr::null()))?,
                close: H5Sclose,
            };
            if n_rows_local == 0 {
                hdf5::h5check(H5Sselect_none(mem_space.id))?;
            }
            let n_local = (n_rows_local * ncol) as usize;
            debug_assert_eq!(H5Sget_select_npoints(file_space.id) as usize, n_local);
            Ok(Shape {
                dims,
                file_space,
                mem_space,
                n_local,
            })
        })
    }
}

/// The open HDF5 state. Field order is the close order: spaces and groups before the file.
struct H5State {
    cell: Shape,
    node: Shape,
    node_vec: Shape,
    tri: Shape,
    dxpl: Hid,
    steps_group: Group,
    file: File,
}

/// One written step, kept for `/time` and the XDMF.
#[derive(Debug, Clone)]
struct StepRecord {
    time: f64,
    node: Vec<String>,
    node_vectors: Vec<String>,
    cell: Vec<String>,
}

/// Collective writer of one HDF5 field file (+ XDMF) for a partitioned triangle mesh. See the
/// module documentation for the layout and the collective protocol.
pub struct FieldWriter {
    /// Closed first (declaration order), before the temporary file is removed.
    h5: Option<H5State>,
    /// Rank 0 only: removes `<path>.tmp` unless the file was committed.
    guard: Option<TempFileGuard>,
    comm: SimpleCommunicator,
    path: PathBuf,
    n_tri: u64,
    n_owned: usize,
    steps: Vec<StepRecord>,
    stats: std::cell::Cell<IoModeStats>,
}

/// FNV-1a, for cheap cross-rank agreement checks.
fn fnv(hash: &mut u64, bytes: &[u8]) {
    for &b in bytes {
        *hash ^= u64::from(b);
        *hash = hash.wrapping_mul(0x0100_0000_01b3);
    }
}

const FNV_START: u64 = 0xcbf2_9ce4_8422_2325;

fn valid_name(name: &str) -> bool {
    !name.is_empty()
        && !name.starts_with('.')
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.' | '+'))
}

impl FieldWriter {
    /// Collective. Creates `<path>.tmp` with the MPI-IO driver on `comm` and writes the mesh.
    ///
    /// `owned_triangles`: this rank's global triangle ids, strictly increasing, each `<
    /// n_triangles_global`; over all ranks they must partition `0..n_triangles_global` (the
    /// total count is checked). `node_xy`: 3 points per owned triangle, in owned order.
    /// `triangle_region`: one id per owned triangle.
    pub fn create(
        comm: &SimpleCommunicator,
        path: &Path,
        n_triangles_global: u64,
        owned_triangles: &[u64],
        node_xy: &[[f64; 2]],
        triangle_region: &[u32],
    ) -> Result<Self, OutputError> {
        let comm = comm.duplicate();
        let rank = comm.rank();
        let path = path.to_path_buf();
        let tmp = temp_path(&path);

        // Local validation, then one agreement (also on the global count).
        let n_owned = owned_triangles.len();
        let mut problem: Option<String> = None;
        if n_triangles_global == 0 {
            problem = Some("the mesh has no triangles".into());
        } else if xdmf_path_for(&path) == path {
            problem = Some("the HDF5 file must not have the .xdmf extension".into());
        } else if path
            .file_name()
            .and_then(|n| n.to_str())
            .is_none_or(|n| n.contains(':'))
        {
            problem = Some("the file name must be UTF-8 without ':' (XDMF syntax)".into());
        } else if node_xy.len() != 3 * n_owned {
            problem = Some(format!(
                "node_xy has {} points, expected 3 x {n_owned} owned triangles",
                node_xy.len()
            ));
        } else if triangle_region.len() != n_owned {
            problem = Some(format!(
                "triangle_region has {} entries, expected {n_owned}",
                triangle_region.len()
            ));
        } else if owned_triangles.windows(2).any(|w| w[0] >= w[1]) {
            problem = Some("owned_triangles is not strictly increasing".into());
        } else if owned_triangles
            .last()
            .is_some_and(|&t| t >= n_triangles_global)
        {
            problem = Some(format!(
                "owned triangle id {} >= n_triangles_global {n_triangles_global}",
                owned_triangles[n_owned - 1]
            ));
        }
        let mut h = FNV_START;
        fnv(&mut h, &n_triangles_global.to_le_bytes());
        fnv(&mut h, path.as_os_str().as_encoded_bytes());
        Self::agree_on(&comm, &tmp, "checking the arguments", problem, h)?;
        let mut total: u64 = 0;
        comm.all_reduce_into(&(n_owned as u64), &mut total, SystemOperation::sum());
        if total != n_triangles_global {
            return Err(OutputError::Invalid {
                path: tmp,
                what: format!(
                    "the ranks own {total} triangles in all, the mesh has {n_triangles_global}"
                ),
            });
        }

        let guard = (rank == 0).then(|| TempFileGuard::new(&path));
        let mut w = FieldWriter {
            h5: None,
            guard,
            comm,
            path,
            n_tri: n_triangles_global,
            n_owned,
            steps: Vec::new(),
            stats: std::cell::Cell::new(IoModeStats::default()),
        };

        // Runs of consecutive owned ids.
        let mut runs: Vec<(u64, u64)> = Vec::new();
        for &t in owned_triangles {
            match runs.last_mut() {
                Some((a, len)) if *a + *len == t => *len += 1,
                _ => runs.push((t, 1)),
            }
        }

        let raw_comm = w.comm.as_raw();
        let file = w.collective("creating the file (MPI-IO driver)", || {
            File::with_options()
                .with_fapl(|p| {
                    p.mpio(raw_comm, None)
                        .all_coll_metadata_ops(true)
                        .coll_metadata_write(true)
                })
                .create(&tmp)
        })?;
        let n = w.n_tri;
        let state = w.collective("creating the dataspaces and groups", || {
            let dxpl = hdf5::sync::sync(|| unsafe {
                let id = hdf5::h5check(H5Pcreate(*H5P_CLS_DATASET_XFER))?;
                let dxpl = Hid {
                    id,
                    close: H5Pclose,
                };
                hdf5::h5check(H5Pset_dxpl_mpio(
                    dxpl.id,
                    H5FD_mpio_xfer_t::H5FD_MPIO_COLLECTIVE,
                ))?;
                Ok::<_, hdf5::Error>(dxpl)
            })?;
            file.new_attr::<u64>()
                .create("n_triangles")?
                .write_scalar(&n)?;
            let steps_group = file.create_group("steps")?;
            Ok(H5State {
                cell: Shape::per_triangle(n, &runs, 1, None)?,
                node: Shape::per_triangle(n, &runs, 3, None)?,
                node_vec: Shape::per_triangle(n, &runs, 3, Some(2))?,
                tri: Shape::per_triangle(n, &runs, 1, Some(3))?,
                dxpl,
                steps_group,
                file,
            })
        })?;
        w.h5 = Some(state);

        // The mesh.
        let mesh = w.collective("creating /mesh", || w.state().file.create_group("mesh"))?;
        let st = w.state();
        let conn: Vec<i64> = owned_triangles
            .iter()
            .flat_map(|&t| {
                let p = 3 * t as i64;
                [p, p + 1, p + 2]
            })
            .collect();
        let (tri_dims, node_vec_dims, cell_dims) = (
            st.tri.dims.clone(),
            st.node_vec.dims.clone(),
            st.cell.dims.clone(),
        );
        let d = w.create_dataset::<f64>(&mesh, "points", &node_vec_dims)?;
        w.write_f64(&d, Which::NodeVec, node_xy.as_flattened(), "/mesh/points")?;
        let d = w.create_dataset::<i64>(&mesh, "triangles", &tri_dims)?;
        w.write_raw(
            &d,
            Which::Tri,
            *H5T_NATIVE_INT64,
            conn.as_ptr().cast(),
            conn.len(),
            "/mesh/triangles",
        )?;
        let d = w.create_dataset::<u32>(&mesh, "region", &cell_dims)?;
        w.write_raw(
            &d,
            Which::Cell,
            *H5T_NATIVE_UINT32,
            triangle_region.as_ptr().cast(),
            triangle_region.len(),
            "/mesh/region",
        )?;
        Ok(w)
    }

    /// Collective. Appends output step `k = n_steps()` at `time` with node scalar fields (3
    /// values per owned triangle, owned order), cell scalar fields (1 per owned triangle) and
    /// node vector fields (3 `[x, y]` per owned triangle). Names: `[A-Za-z0-9_.+-]`, unique
    /// within the step, identical on all ranks (checked).
    pub fn write_step(
        &mut self,
        time: f64,
        node_fields: &[(&str, &[f64])],
        cell_fields: &[(&str, &[f64])],
        node_vectors: &[(&str, &[[f64; 2]])],
    ) -> Result<(), OutputError> {
        let k = self.steps.len();
        let n_owned = self.n_owned;
        let mut problem: Option<String> = None;
        let mut names: Vec<&str> = Vec::new();
        if !time.is_finite() {
            problem = Some(format!("step time {time} is not finite"));
        }
        for (kind, name, len, want) in node_fields
            .iter()
            .map(|(n, v)| ("node field", *n, v.len(), 3 * n_owned))
            .chain(
                cell_fields
                    .iter()
                    .map(|(n, v)| ("cell field", *n, v.len(), n_owned)),
            )
            .chain(
                node_vectors
                    .iter()
                    .map(|(n, v)| ("node vector", *n, v.len(), 3 * n_owned)),
            )
        {
            if problem.is_some() {
                break;
            }
            if !valid_name(name) {
                problem = Some(format!("{kind} name {name:?} is not [A-Za-z0-9_.+-]+"));
            } else if names.contains(&name) {
                problem = Some(format!("field name {name:?} appears twice in step {k}"));
            } else if len != want {
                problem = Some(format!(
                    "{kind} {name:?} has {len} values on this rank, expected {want}"
                ));
            }
            names.push(name);
        }
        let mut h = FNV_START;
        fnv(&mut h, &time.to_bits().to_le_bytes());
        for (tag, list) in [(b'n', node_fields.len()), (b'c', cell_fields.len())] {
            fnv(&mut h, &[tag]);
            fnv(&mut h, &list.to_le_bytes());
        }
        for name in &names {
            fnv(&mut h, name.as_bytes());
            fnv(&mut h, &[0]);
        }
        let tmp = temp_path(&self.path);
        Self::agree_on(&self.comm, &tmp, &format!("checking step {k}"), problem, h)?;

        let group = self.collective(&format!("creating /steps/{k}"), || {
            let g = self.state().steps_group.create_group(&k.to_string())?;
            g.new_attr::<f64>().create("time")?.write_scalar(&time)?;
            Ok(g)
        })?;
        let (node_dims, cell_dims, vec_dims) = {
            let st = self.state();
            (
                st.node.dims.clone(),
                st.cell.dims.clone(),
                st.node_vec.dims.clone(),
            )
        };
        for (name, values) in node_fields {
            let d = self.create_dataset::<f64>(&group, name, &node_dims)?;
            self.write_f64(&d, Which::Node, values, &format!("/steps/{k}/{name}"))?;
        }
        for (name, values) in cell_fields {
            let d = self.create_dataset::<f64>(&group, name, &cell_dims)?;
            self.write_f64(&d, Which::Cell, values, &format!("/steps/{k}/{name}"))?;
        }
        for (name, values) in node_vectors {
            let d = self.create_dataset::<f64>(&group, name, &vec_dims)?;
            self.write_f64(
                &d,
                Which::NodeVec,
                values.as_flattened(),
                &format!("/steps/{k}/{name}"),
            )?;
        }
        self.steps.push(StepRecord {
            time,
            node: node_fields.iter().map(|(n, _)| n.to_string()).collect(),
            node_vectors: node_vectors.iter().map(|(n, _)| n.to_string()).collect(),
            cell: cell_fields.iter().map(|(n, _)| n.to_string()).collect(),
        });
        Ok(())
    }

    /// Collective. Writes `/time`, closes the file, renames `<path>.tmp` to `path` and writes
    /// the XDMF index ([`xdmf_path_for`]`(path)`, atomically, by rank 0). Returns the XDMF
    /// path (the HDF5 file is `path`). On any failure no final file appears.
    pub fn finish(mut self) -> Result<PathBuf, OutputError> {
        let n_steps = self.steps.len() as u64;
        let times: Vec<f64> = self.steps.iter().map(|s| s.time).collect();
        let is_root = self.comm.rank() == 0;
        let time_shape = self.collective("preparing /time", || {
            Shape::root_only(n_steps, None, is_root)
        })?;
        let d = self.create_dataset::<f64>(&self.state().file, "time", &[n_steps])?;
        self.write_with(
            &d,
            &time_shape,
            *H5T_NATIVE_DOUBLE,
            times.as_ptr().cast(),
            if is_root { times.len() } else { 0 },
            "/time",
        )?;
        drop(d);
        drop(time_shape);
        self.collective("writing attribute n_steps", || {
            self.state()
                .file
                .new_attr::<u64>()
                .create("n_steps")?
                .write_scalar(&n_steps)
        })?;
        let state = self.h5.take().expect("open writer");
        self.collective("closing the file", move || {
            let H5State {
                cell,
                node,
                node_vec,
                tri,
                dxpl,
                steps_group,
                file,
            } = state;
            drop((cell, node, node_vec, tri, dxpl, steps_group));
            file.close()
        })?;

        // All ranks have closed the file (the agreement above is a barrier). Rank 0 commits.
        let xdmf_path = xdmf_path_for(&self.path);
        let mut result: Option<OutputError> = None;
        if let Some(guard) = self.guard.take() {
            let text = temporal_xdmf(&self.xdmf_mesh(), &self.xdmf_steps());
            // XDMF first under its temporary name, then the HDF5 rename, then the XDMF rename:
            // a failure anywhere leaves neither final file from this run.
            let xguard = TempFileGuard::new(&xdmf_path);
            let r = std::fs::write(xguard.temp_path(), text.as_bytes())
                .map_err(|source| OutputError::Io {
                    path: xguard.temp_path().to_path_buf(),
                    what: "writing the XDMF index".into(),
                    source,
                })
                .and_then(|_| guard.commit())
                .and_then(|_| xguard.commit());
            if let Err(e) = r {
                let _ = std::fs::remove_file(&self.path);
                result = Some(e);
            }
        }
        let mut ok: i32 = i32::from(result.is_none());
        self.comm.process_at_rank(0).broadcast_into(&mut ok);
        match result {
            Some(e) => Err(e),
            None if ok == 0 => Err(OutputError::OtherRank {
                path: self.path.clone(),
                what: "committing the file".into(),
            }),
            None => Ok(xdmf_path),
        }
    }

    /// Number of steps written so far.
    pub fn n_steps(&self) -> usize {
        self.steps.len()
    }

    /// The final HDF5 path (the file is written as `<path>.tmp` until `finish`).
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// How the library performed this rank's dataset writes so far.
    pub fn io_mode_stats(&self) -> IoModeStats {
        self.stats.get()
    }

    // ----- internals -----

    fn state(&self) -> &H5State {
        self.h5.as_ref().expect("HDF5 state of an open writer")
    }

    /// All ranks learn whether every rank succeeded; a local error is returned as is, a remote
    /// one as `OtherRank`. `hash` must agree too (same arguments on all ranks).
    fn agree_on(
        comm: &SimpleCommunicator,
        path: &Path,
        what: &str,
        problem: Option<String>,
        hash: u64,
    ) -> Result<(), OutputError> {
        let local = [u64::from(problem.is_none()), hash, !hash];
        let mut global = [0u64; 3];
        comm.all_reduce_into(&local[..], &mut global[..], SystemOperation::min());
        if let Some(what) = problem {
            return Err(OutputError::Invalid {
                path: path.to_path_buf(),
                what,
            });
        }
        if global[0] == 0 {
            return Err(OutputError::OtherRank {
                path: path.to_path_buf(),
                what: what.to_string(),
            });
        }
        if global[1] != hash || !global[2] != hash {
            return Err(OutputError::Invalid {
                path: path.to_path_buf(),
                what: format!("{what}: the ranks passed different arguments"),
            });
        }
        Ok(())
    }

    /// Runs one collective HDF5 operation and makes all ranks agree on its success.
    fn collective<T>(
        &self,
        what: &str,
        op: impl FnOnce() -> hdf5::Result<T>,
    ) -> Result<T, OutputError> {
        let r = op();
        let ok = i32::from(r.is_ok());
        let mut all = 0i32;
        self.comm
            .all_reduce_into(&ok, &mut all, SystemOperation::min());
        let path = temp_path(&self.path);
        match r {
            Err(source) => Err(OutputError::Hdf5 {
                path,
                what: what.to_string(),
                source,
            }),
            Ok(_) if all == 0 => Err(OutputError::OtherRank {
                path,
                what: what.to_string(),
            }),
            Ok(v) => Ok(v),
        }
    }

    fn create_dataset<T: hdf5::H5Type>(
        &self,
        group: &Group,
        name: &str,
        dims: &[hsize_t],
    ) -> Result<Dataset, OutputError> {
        let shape: Vec<usize> = dims.iter().map(|&d| d as usize).collect();
        self.collective(&format!("creating dataset {name}"), || {
            group
                .new_dataset::<T>()
                .no_chunk()
                .fill_time(FillTime::Never)
                .obj_track_times(false)
                .shape(shape)
                .create(name)
        })
    }

    fn write_f64(
        &self,
        d: &Dataset,
        which: Which,
        values: &[f64],
        what: &str,
    ) -> Result<(), OutputError> {
        self.write_raw(
            d,
            which,
            *H5T_NATIVE_DOUBLE,
            values.as_ptr().cast(),
            values.len(),
            what,
        )
    }

    fn write_raw(
        &self,
        d: &Dataset,
        which: Which,
        mem_type: hid_t,
        buf: *const c_void,
        n_values: usize,
        what: &str,
    ) -> Result<(), OutputError> {
        let st = self.state();
        let shape = match which {
            Which::Cell => &st.cell,
            Which::Node => &st.node,
            Which::NodeVec => &st.node_vec,
            Which::Tri => &st.tri,
        };
        self.write_with(d, shape, mem_type, buf, n_values, what)
    }

    /// The collective `H5Dwrite` of `n_values` elements at `buf` (checked against the shape;
    /// the lengths were validated before, so a mismatch is a bug of this module).
    fn write_with(
        &self,
        d: &Dataset,
        shape: &Shape,
        mem_type: hid_t,
        buf: *const c_void,
        n_values: usize,
        what: &str,
    ) -> Result<(), OutputError> {
        assert_eq!(n_values, shape.n_local, "{what}: buffer/selection mismatch");
        let dxpl = self.state().dxpl.id;
        let dset = d.id();
        let (fs, ms) = (shape.file_space.id, shape.mem_space.id);
        let mut mode: c_int = -1;
        let mut cause_local: u32 = 0;
        let mut cause_global: u32 = 0;
        let r = self.collective(&format!("writing {what}"), || {
            hdf5::sync::sync(|| unsafe {
                hdf5::h5check(H5Dwrite(dset, mem_type, ms, fs, dxpl, buf))?;
                if H5Pget_mpio_actual_io_mode(dxpl, &mut mode) < 0 {
                    mode = -1;
                }
                if mode == H5D_MPIO_NO_COLLECTIVE {
                    H5Pget_mpio_no_collective_cause(dxpl, &mut cause_local, &mut cause_global);
                }
                Ok(())
            })
        });
        let mut stats = self.stats.get();
        stats.writes += 1;
        if mode > H5D_MPIO_NO_COLLECTIVE {
            stats.collective += 1;
        } else {
            stats.last_no_collective_cause = cause_global | cause_local;
        }
        self.stats.set(stats);
        r
    }

    fn xdmf_mesh(&self) -> XdmfMesh {
        let h5_file = self
            .path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        XdmfMesh {
            h5_file,
            n_points: 3 * self.n_tri,
            n_cells: self.n_tri,
            points_path: "/mesh/points".into(),
            triangles_path: "/mesh/triangles".into(),
            triangles_type: NumberType::Int64,
            static_attributes: vec![XdmfAttribute {
                name: "region".into(),
                center: Center::Cell,
                components: 1,
                number_type: NumberType::UInt32,
                h5_path: "/mesh/region".into(),
            }],
        }
    }

    fn xdmf_steps(&self) -> Vec<XdmfStep> {
        self.steps
            .iter()
            .enumerate()
            .map(|(k, s)| {
                let attr = |name: &String, center, components| XdmfAttribute {
                    name: name.clone(),
                    center,
                    components,
                    number_type: NumberType::Float64,
                    h5_path: format!("/steps/{k}/{name}"),
                };
                let mut attributes: Vec<XdmfAttribute> =
                    s.node.iter().map(|n| attr(n, Center::Node, 1)).collect();
                attributes.extend(s.node_vectors.iter().map(|n| attr(n, Center::Node, 2)));
                attributes.extend(s.cell.iter().map(|n| attr(n, Center::Cell, 1)));
                XdmfStep {
                    time: s.time,
                    attributes,
                }
            })
            .collect()
    }
}

#[derive(Debug, Clone, Copy)]
enum Which {
    Cell,
    Node,
    NodeVec,
    Tri,
}

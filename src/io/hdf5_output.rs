//! Parallel HDF5 field output (MPI-IO driver, collective transfers) and the XDMF index beside
//! it. Owns the file layout:
//!
//! ```text
//! /mesh/points      f64 [3N, 2]  node coordinates, node 3t+i is vertex i of triangle t
//! /mesh/triangles   i64 [N, 3]   connectivity, row t = [3t, 3t+1, 3t+2] (points never shared)
//! /mesh/region      u32 [N]      region id per triangle
//! /steps/<k>        group, attribute `time` (f64), k = 0, 1, ... in write order
//! /steps/<k>/<name> f64 [3N] (node scalar), [3N, 3] (node vector, z = 0) or [N] (cell scalar)
//! /time             f64 [n_steps] the step times, written by `finish`
//! ```
//!
//! attributes on `/`: `n_triangles` (u64), `n_steps` (u64, written by `finish`).
//! Node vectors have 3 components (z = 0) so that every XDMF reader and VTK filter takes them
//! as vectors (ParaView's Xdmf3 reader passes a 2-component array on as is, and Warp By
//! Vector needs 3); files of earlier versions with `[3N, 2]` vectors are still continued by
//! [`FieldWriter::reopen`] with their 2 components indexed.
//! The connectivity is stored as signed 64-bit integers (XDMF "Int" 8), which every XDMF
//! reader (ParaView's Xdmf3 and legacy readers, meshio) accepts. Datasets are contiguous
//! (no chunking, no fill) so collective MPI-IO applies.
//!
//! How rows reach the file ([`WriteStrategy`]): with `Direct`, every rank writes the rows of
//! the triangles it owns (sorted global ids, any pattern): the file selection is the union of
//! hyperslabs of its runs of consecutive ids (built once per shape at `create`), the memory
//! side its contiguous buffer. With `Redistribute`, the values first travel by one
//! `MPI_Alltoallv` to the rank whose balanced block `[r N / p, (r + 1) N / p)` of global ids
//! holds them, and every rank writes one contiguous hyperslab. Both use `H5Dwrite` with a
//! transfer property list set to `H5FD_MPIO_COLLECTIVE`; ranks with nothing to write take part
//! with an empty (`H5Sselect_none`) selection. Scattered ownership (METIS parts of a mesh
//! numbered in generation order) makes `Direct` transfers fine-grained and slow in MPI-IO, so
//! `Auto` (the default) picks `Redistribute` unless every rank owns few runs. The layout and
//! the content of the file do not depend on the strategy or the number of ranks.
//!
//! All methods are collective over the communicator given to [`FieldWriter::create`]. After
//! every collective HDF5 operation the ranks agree (one small all-reduce) on success, so a
//! local failure makes every rank return an error instead of leaving the others blocked in
//! the next collective call.
//!
//! Readable at every instant: a running writer writes `<stem>.partial.h5` ([`live_path`]),
//! created exclusively (a stale file or a link planted at that name is removed first, never
//! followed). After the mesh and after every step the file is flushed (valid on disk) and rank
//! 0 rewrites `<stem>.partial.xdmf` atomically, naming only the steps complete in it, so
//! ParaView or meshio can open a running or a killed run. [`FieldWriter::finish`] closes the
//! file and commits the pair: the final XDMF is written under a temporary name, the partial
//! XDMF and the previous run's final XDMF are removed, the HDF5 file is renamed onto `path`,
//! then the XDMF onto `<stem>.xdmf`; at no instant does an XDMF name a dataset its HDF5 file
//! lacks, and a failure never deletes an earlier complete output. [`FieldWriter::reopen`]
//! continues a partial file after a restart (later steps dropped). Dropping an unfinished
//! writer leaves the partial pair as it was after its last step. The writer holds HDF5
//! handles and a duplicated communicator: it must be finished or dropped (on all ranks)
//! before the MPI `Universe` is dropped.

use std::cell::Cell;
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
    H5S_seloper_t, H5Sclose, H5Scombine_select, H5Screate_simple, H5Sget_select_npoints,
    H5Sselect_hyperslab, H5Sselect_none,
};
use hdf5_sys::h5t::{H5T_NATIVE_DOUBLE, H5T_NATIVE_INT64, H5T_NATIVE_UINT32, H5T_NATIVE_UINT8};
use mpi::collective::SystemOperation;
use mpi::datatype::{Equivalence, Partition, PartitionMut};
use mpi::raw::AsRaw;
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;
use mpi::Count;

use super::atomic::{remove_if_present, write_bytes_atomic, write_new, TempFileGuard};
use super::xdmf::{
    single_grid_xdmf, temporal_xdmf, Center, NumberType, XdmfAttribute, XdmfMesh, XdmfStep,
};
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

/// `WriteStrategy::Auto` writes directly when no rank owns more runs of consecutive ids.
pub const AUTO_DIRECT_MAX_RUNS: usize = 1024;

/// The XDMF file written beside an HDF5 field file: same directory and stem, `.xdmf`.
pub fn xdmf_path_for(h5_path: &Path) -> PathBuf {
    h5_path.with_extension("xdmf")
}

/// The single-grid XDMF beside a field file `<stem>.h5`: `<stem>_mesh.xdmf` (the mesh and the
/// last step, for `meshio.read`).
pub fn mesh_xdmf_path_for(h5_path: &Path) -> PathBuf {
    let stem = h5_path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    h5_path.with_file_name(format!("{stem}_mesh.xdmf"))
}

/// `<stem>.partial.h5` beside `path` (`out/run.h5` -> `out/run.partial.h5`): the file a
/// running writer writes; its index is [`xdmf_path_for`] of it (`out/run.partial.xdmf`).
pub fn live_path(path: &Path) -> PathBuf {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let ext = path
        .extension()
        .map(|e| format!(".{}", e.to_string_lossy()))
        .unwrap_or_default();
    path.with_file_name(format!("{stem}.partial{ext}"))
}

/// The MPI-IO file access of every file this module and the reader open: collective
/// transfers of metadata too, so that all ranks issue the same calls.
pub(super) fn mpio_builder(comm: mpi::ffi::MPI_Comm) -> hdf5::FileBuilder {
    let mut b = File::with_options();
    b.with_fapl(|p| {
        p.mpio(comm, None)
            .all_coll_metadata_ops(true)
            .coll_metadata_write(true)
    });
    b
}

/// All ranks learn whether every rank's step succeeded: a local error is returned as is, a
/// remote one as `OtherRank` naming `path`, so that no rank is left waiting in the next
/// collective call.
pub(super) fn agree<T>(
    comm: &SimpleCommunicator,
    path: &Path,
    r: Result<T, OutputError>,
    what: &str,
) -> Result<T, OutputError> {
    let ok = i32::from(r.is_ok());
    let mut all = 0i32;
    comm.all_reduce_into(&ok, &mut all, SystemOperation::min());
    match r {
        Ok(_) if all == 0 => Err(OutputError::OtherRank {
            path: path.to_path_buf(),
            what: what.to_string(),
        }),
        r => r,
    }
}

/// How the rows of the owned triangles reach the file (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WriteStrategy {
    /// Every rank writes its owned rows (file selection: union of hyperslabs of its runs).
    Direct,
    /// One `MPI_Alltoallv` per dataset to balanced contiguous blocks, then one contiguous
    /// hyperslab per rank. Costs a receive and a block buffer of one field per rank.
    Redistribute,
    /// `Direct` when every rank owns at most [`AUTO_DIRECT_MAX_RUNS`] runs, else
    /// `Redistribute`.
    Auto,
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
pub(super) struct Hid {
    pub(super) id: hid_t,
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

/// Element types written by this module: the HDF5 native memory type and MPI equivalence.
pub(super) trait Native: Copy + Default + Equivalence + hdf5::H5Type {
    fn mem_type() -> hid_t;
}

impl Native for f64 {
    fn mem_type() -> hid_t {
        *H5T_NATIVE_DOUBLE
    }
}

impl Native for u8 {
    fn mem_type() -> hid_t {
        *H5T_NATIVE_UINT8
    }
}

impl Native for i64 {
    fn mem_type() -> hid_t {
        *H5T_NATIVE_INT64
    }
}

impl Native for u32 {
    fn mem_type() -> hid_t {
        *H5T_NATIVE_UINT32
    }
}

/// The file dataspace with this rank's selection and the matching memory dataspace for one
/// dataset shape.
pub(super) struct Shape {
    /// Global dataset dimensions.
    pub(super) dims: Vec<hsize_t>,
    pub(super) file_space: Hid,
    pub(super) mem_space: Hid,
    /// Elements this rank writes (all columns counted).
    pub(super) n_local: usize,
}

impl Shape {
    /// Rows `rows_per_tri * t .. rows_per_tri * (t + 1)` (all `cols` columns; 1-D when `cols`
    /// is `None`) of every triangle `t` in `runs` (`(first, count)` of consecutive ids).
    pub(super) fn per_triangle(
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
        let ncol = cols.unwrap_or(1);
        let dims: Vec<hsize_t> = match cols {
            None => vec![n_rows],
            Some(c) => vec![n_rows, c],
        };
        let groups = strided_groups(blocks);
        let n_rows_local: u64 = groups.iter().map(|g| g.count * g.len).sum();
        let mem_dims: Vec<hsize_t> = match cols {
            None => vec![n_rows_local],
            Some(c) => vec![n_rows_local, c],
        };
        hdf5::sync::sync(|| unsafe {
            let file_space = select_groups(&dims, &groups)?;
            let mem_space = simple_space(&mem_dims)?;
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

/// Rows `start + i * stride .. + len` for `i < count`: one (strided) hyperslab.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Strided {
    start: u64,
    stride: u64,
    count: u64,
    len: u64,
}

/// Groups sorted, disjoint, non-adjacent row blocks `(first, len)` into strided families of
/// equal blocks at a constant stride (greedy). A cyclic distribution becomes one hyperslab.
fn strided_groups(blocks: impl Iterator<Item = (u64, u64)>) -> Vec<Strided> {
    let mut out: Vec<Strided> = Vec::new();
    for (row, len) in blocks.filter(|b| b.1 > 0) {
        if let Some(g) = out.last_mut() {
            if g.len == len {
                if g.count == 1 {
                    g.stride = row - g.start;
                    g.count = 2;
                    continue;
                }
                if row == g.start + g.count * g.stride {
                    g.count += 1;
                    continue;
                }
            }
        }
        out.push(Strided {
            start: row,
            stride: len,
            count: 1,
            len,
        });
    }
    out
}

/// A simple dataspace of `dims` (everything selected).
unsafe fn simple_space(dims: &[hsize_t]) -> hdf5::Result<Hid> {
    let id = hdf5::h5check(H5Screate_simple(
        dims.len() as c_int,
        dims.as_ptr(),
        std::ptr::null(),
    ))?;
    Ok(Hid {
        id,
        close: H5Sclose,
    })
}

/// Leaves of the selection tree: up to this many hyperslabs are OR-ed one by one.
const SELECT_LEAF: usize = 32;

/// A dataspace of `dims` selecting the union of `groups` (all columns). Successive
/// `H5S_SELECT_OR`s cost O(n^2) in HDF5 1.10 (20 000 blocks: 7 s), so leaves of
/// [`SELECT_LEAF`] hyperslabs are merged pairwise with `H5Scombine_select` (O(n log n):
/// 500 000 blocks in 0.7 s).
unsafe fn select_groups(dims: &[hsize_t], groups: &[Strided]) -> hdf5::Result<Hid> {
    if groups.len() > SELECT_LEAF {
        let (a, b) = groups.split_at(groups.len() / 2);
        let left = select_groups(dims, a)?;
        let right = select_groups(dims, b)?;
        let id = hdf5::h5check(H5Scombine_select(
            left.id,
            H5S_seloper_t::H5S_SELECT_OR,
            right.id,
        ))?;
        return Ok(Hid {
            id,
            close: H5Sclose,
        });
    }
    let space = simple_space(dims)?;
    if groups.is_empty() {
        hdf5::h5check(H5Sselect_none(space.id))?;
    }
    let ncol = dims.get(1).copied().unwrap_or(1);
    for (i, g) in groups.iter().enumerate() {
        let start = [g.start, 0];
        let stride = [g.stride, 1];
        let count = [g.count, 1];
        let block = [g.len, ncol];
        let op = if i == 0 {
            H5S_seloper_t::H5S_SELECT_SET
        } else {
            H5S_seloper_t::H5S_SELECT_OR
        };
        hdf5::h5check(H5Sselect_hyperslab(
            space.id,
            op,
            start.as_ptr(),
            stride.as_ptr(),
            count.as_ptr(),
            block.as_ptr(),
        ))?;
    }
    Ok(space)
}

/// Runs `(first, count)` of consecutive ids of a sorted id list.
pub(super) fn runs_of(ids: &[u64]) -> Vec<(u64, u64)> {
    let mut runs: Vec<(u64, u64)> = Vec::new();
    for &t in ids {
        match runs.last_mut() {
            Some((a, len)) if *a + *len == t => *len += 1,
            _ => runs.push((t, 1)),
        }
    }
    runs
}

/// First id of rank `r`'s balanced block of `n` ids over `p` ranks.
fn block_start(n: u64, p: u64, r: u64) -> u64 {
    ((u128::from(n) * u128::from(r)) / u128::from(p)) as u64
}

/// The all-to-all plan from owned triangles to balanced blocks (per triangle; counts are
/// scaled by the values per triangle of each dataset).
struct Exchange {
    send_counts: Vec<Count>,
    send_displs: Vec<Count>,
    recv_counts: Vec<Count>,
    recv_displs: Vec<Count>,
    /// Block position (id - block start) of each received triangle, in receive order.
    position: Vec<u32>,
}

impl Exchange {
    /// Collective. Sends the owned ids to their block owners and checks that the blocks are
    /// covered exactly once. Returns the plan, or a description of this rank's problem.
    fn plan(comm: &SimpleCommunicator, n: u64, owned: &[u64]) -> Result<Exchange, String> {
        let p = comm.size() as usize;
        let r = comm.rank() as u64;
        let mut send_counts: Vec<Count> = vec![0; p];
        let mut dest = 0usize;
        for &t in owned {
            while t >= block_start(n, p as u64, dest as u64 + 1) {
                dest += 1;
            }
            send_counts[dest] += 1;
        }
        let mut recv_counts: Vec<Count> = vec![0; p];
        comm.all_to_all_into(&send_counts[..], &mut recv_counts[..]);
        let displs = |c: &[Count]| -> Vec<Count> {
            c.iter()
                .scan(0, |acc, &x| {
                    let d = *acc;
                    *acc += x;
                    Some(d)
                })
                .collect()
        };
        let (send_displs, recv_displs) = (displs(&send_counts), displs(&recv_counts));
        let n_recv: usize = recv_counts.iter().map(|&c| c as usize).sum();
        let mut ids = vec![0u64; n_recv];
        comm.all_to_all_varcount_into(
            &Partition::new(owned, &send_counts[..], &send_displs[..]),
            &mut PartitionMut::new(&mut ids[..], &recv_counts[..], &recv_displs[..]),
        );
        let (lo, hi) = (block_start(n, p as u64, r), block_start(n, p as u64, r + 1));
        let mut seen = vec![false; (hi - lo) as usize];
        let mut position = Vec::with_capacity(n_recv);
        for &t in &ids {
            // Ids were routed by block, so lo <= t < hi.
            let pos = (t - lo) as usize;
            if std::mem::replace(&mut seen[pos], true) {
                return Err(format!("triangle {t} is owned by more than one rank"));
            }
            position.push(pos as u32);
        }
        if let Some(pos) = seen.iter().position(|&s| !s) {
            return Err(format!("triangle {} is owned by no rank", lo + pos as u64));
        }
        Ok(Exchange {
            send_counts,
            send_displs,
            recv_counts,
            recv_displs,
            position,
        })
    }

    /// Collective. `values` (`k` per owned triangle, owned order) rearranged into this rank's
    /// block (`k` per block triangle, global order).
    fn to_block<T: Native>(&self, comm: &SimpleCommunicator, values: &[T], k: usize) -> Vec<T> {
        let scale = |c: &[Count]| -> Vec<Count> { c.iter().map(|&x| x * k as Count).collect() };
        let (sc, sd) = (scale(&self.send_counts), scale(&self.send_displs));
        let (rc, rd) = (scale(&self.recv_counts), scale(&self.recv_displs));
        let mut recv = vec![T::default(); self.position.len() * k];
        comm.all_to_all_varcount_into(
            &Partition::new(values, &sc[..], &sd[..]),
            &mut PartitionMut::new(&mut recv[..], &rc[..], &rd[..]),
        );
        let mut block = vec![T::default(); self.position.len() * k];
        if k == 1 {
            for (&pos, &v) in self.position.iter().zip(&recv) {
                block[pos as usize] = v;
            }
        } else {
            for (&pos, chunk) in self.position.iter().zip(recv.chunks_exact(k)) {
                let at = pos as usize * k;
                block[at..at + k].copy_from_slice(chunk);
            }
        }
        block
    }
}

/// A dataset transfer property list for collective MPI-IO transfers.
pub(super) fn collective_dxpl() -> hdf5::Result<Hid> {
    hdf5::sync::sync(|| unsafe {
        let id = hdf5::h5check(H5Pcreate(*H5P_CLS_DATASET_XFER))?;
        let dxpl = Hid {
            id,
            close: H5Pclose,
        };
        hdf5::h5check(H5Pset_dxpl_mpio(
            dxpl.id,
            H5FD_mpio_xfer_t::H5FD_MPIO_COLLECTIVE,
        ))?;
        Ok(dxpl)
    })
}

/// The open HDF5 state. Field order is the close order: spaces and groups before the file.
struct H5State {
    cell: Shape,
    node: Shape,
    node_vec: Shape,
    node_vec3: Shape,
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
    /// Name and number of components (3; 2 in steps of files written before 3 were).
    node_vectors: Vec<(String, usize)>,
    cell: Vec<String>,
}

/// Collective writer of one HDF5 field file (+ XDMF) for a partitioned triangle mesh. See the
/// module documentation for the layout and the collective protocol.
pub struct FieldWriter {
    h5: Option<H5State>,
    comm: SimpleCommunicator,
    /// The final name and the name written while running ([`live_path`]).
    path: PathBuf,
    live: PathBuf,
    /// Write the XDMF index (the partial one after every step, the final one at `finish`).
    index: bool,
    n_tri: u64,
    n_owned: usize,
    /// `Some` with [`WriteStrategy::Redistribute`].
    exchange: Option<Exchange>,
    /// The `(first, count)` runs of triangles this rank's selections cover in the file.
    file_runs: Vec<(u64, u64)>,
    steps: Vec<StepRecord>,
    stats: Cell<IoModeStats>,
}

/// A writer dropped without a step written (a run refused before its first output, a failed
/// checkpoint) leaves nothing: its partial files are removed (after the file is closed, on
/// every rank). One with steps leaves its partial pair, readable up to its last step.
impl Drop for FieldWriter {
    fn drop(&mut self) {
        drop(self.h5.take());
        if self.steps.is_empty() && self.comm.rank() == 0 {
            let _ = remove_if_present(&self.live);
            let _ = remove_if_present(&xdmf_path_for(&self.live));
        }
    }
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

/// Which per-triangle shape a dataset has.
#[derive(Debug, Clone, Copy)]
enum Which {
    /// `[N]`
    Cell,
    /// `[3N]`
    Node,
    /// `[3N, 2]` (the mesh points)
    NodeVec,
    /// `[3N, 3]` (step vectors)
    NodeVec3,
    /// `[N, 3]`
    Tri,
}

impl Which {
    /// Values per triangle.
    fn per_triangle(self) -> usize {
        match self {
            Which::Cell => 1,
            Which::Node | Which::Tri => 3,
            Which::NodeVec => 6,
            Which::NodeVec3 => 9,
        }
    }
}

/// Sets string attribute `name` of `loc` (replacing one of that name): a 1-D array of
/// `values` with `list`, else the scalar `values[0]`.
fn set_string_attr(
    loc: &hdf5::Location,
    name: &str,
    values: &[&str],
    list: bool,
) -> hdf5::Result<()> {
    use hdf5::types::VarLenUnicode;
    if loc.attr_names()?.iter().any(|a| a == name) {
        loc.delete_attr(name)?;
    }
    let v: Vec<VarLenUnicode> = values
        .iter()
        .map(|s| {
            s.parse::<VarLenUnicode>()
                .map_err(|e| hdf5::Error::from(e.to_string()))
        })
        .collect::<hdf5::Result<_>>()?;
    if list {
        loc.new_attr::<VarLenUnicode>()
            .shape(v.len())
            .create(name)?
            .write_raw(&v)
    } else {
        let first = v.first().cloned().unwrap_or_default();
        loc.new_attr::<VarLenUnicode>()
            .shape(())
            .create(name)?
            .write_scalar(&first)
    }
}

impl FieldWriter {
    /// Collective. Creates `<path>.tmp` with the MPI-IO driver on `comm` and writes the mesh,
    /// with [`WriteStrategy::Auto`].
    ///
    /// `owned_triangles`: this rank's global triangle ids, strictly increasing; over all
    /// ranks they must partition `0..n_triangles_global` (checked exactly). `node_xy`: 3
    /// points per owned triangle, in owned order. `triangle_region`: one id per owned
    /// triangle.
    pub fn create(
        comm: &SimpleCommunicator,
        path: &Path,
        n_triangles_global: u64,
        owned_triangles: &[u64],
        node_xy: &[[f64; 2]],
        triangle_region: &[u32],
    ) -> Result<Self, OutputError> {
        Self::create_with(
            comm,
            path,
            n_triangles_global,
            owned_triangles,
            node_xy,
            triangle_region,
            WriteStrategy::Auto,
        )
    }

    /// [`create`](Self::create) with an explicit [`WriteStrategy`] (same on all ranks).
    pub fn create_with(
        comm: &SimpleCommunicator,
        path: &Path,
        n_triangles_global: u64,
        owned_triangles: &[u64],
        node_xy: &[[f64; 2]],
        triangle_region: &[u32],
        strategy: WriteStrategy,
    ) -> Result<Self, OutputError> {
        Self::create_full(
            comm,
            path,
            n_triangles_global,
            owned_triangles,
            node_xy,
            triangle_region,
            strategy,
            true,
        )
    }

    /// [`create_with`](Self::create_with); `index: false` writes no XDMF (checkpoints).
    #[allow(clippy::too_many_arguments)]
    pub fn create_full(
        comm: &SimpleCommunicator,
        path: &Path,
        n_triangles_global: u64,
        owned_triangles: &[u64],
        node_xy: &[[f64; 2]],
        triangle_region: &[u32],
        strategy: WriteStrategy,
        index: bool,
    ) -> Result<Self, OutputError> {
        let mut w = Self::prepare(
            comm,
            path,
            n_triangles_global,
            owned_triangles,
            Some((node_xy, triangle_region)),
            strategy,
            index,
        )?;
        // whatever sits at the live name (a stale file, a planted link) is removed, never
        // followed, and the file is created exclusively
        let live = w.live.clone();
        let what = "removing a stale file at the temporary name";
        w.on_root(what, || {
            remove_if_present(&live).map_err(|source| OutputError::Io {
                path: live.clone(),
                what: what.into(),
                source,
            })
        })?;
        let file = w.collective("creating the file (MPI-IO driver)", || {
            mpio_builder(w.comm.as_raw()).create_excl(&live)
        })?;
        let n = w.n_tri;
        w.collective("writing attribute n_triangles", || {
            file.new_attr::<u64>()
                .create("n_triangles")?
                .write_scalar(&n)
        })?;
        let steps_group = w.collective("creating /steps", || file.create_group("steps"))?;
        w.open_state(file, steps_group)?;

        // The mesh.
        let mesh = w.collective("creating /mesh", || w.state().file.create_group("mesh"))?;
        let conn: Vec<i64> = owned_triangles
            .iter()
            .flat_map(|&t| {
                let p = 3 * t as i64;
                [p, p + 1, p + 2]
            })
            .collect();
        w.write_dataset(&mesh, "points", Which::NodeVec, node_xy.as_flattened())?;
        w.write_dataset(&mesh, "triangles", Which::Tri, &conn)?;
        w.write_dataset(&mesh, "region", Which::Cell, triangle_region)?;
        drop(mesh);
        w.publish()?;
        Ok(w)
    }

    /// Collective. Continues the partial file of `path` ([`live_path`]) that an interrupted
    /// run left (closed or not): its first `keep` steps stay, later ones are dropped, and
    /// steps are appended from there. Without a partial file, a copy of the complete file at
    /// `path` is continued (a finished run extended or redone from a checkpoint). The file
    /// must have `n_triangles_global` triangles and at least `keep` complete steps. The
    /// partition may differ from the run that wrote it.
    pub fn reopen(
        comm: &SimpleCommunicator,
        path: &Path,
        n_triangles_global: u64,
        owned_triangles: &[u64],
        keep: usize,
    ) -> Result<Self, OutputError> {
        let mut w = Self::prepare(
            comm,
            path,
            n_triangles_global,
            owned_triangles,
            None,
            WriteStrategy::Auto,
            true,
        )?;
        let live = w.live.clone();
        w.on_root("copying the complete output to continue it", || {
            if live.exists() || !path.exists() {
                return Ok(());
            }
            std::fs::copy(path, &live)
                .map(|_| ())
                .map_err(|source| OutputError::Io {
                    path: live.clone(),
                    what: format!("copying {} to continue it", path.display()),
                    source,
                })
        })?;
        let file = w.collective("opening the partial output of the interrupted run", || {
            mpio_builder(w.comm.as_raw()).open_rw(&live)
        })?;
        let n_file: u64 = w.collective("reading attribute n_triangles", || {
            file.attr("n_triangles")?.read_scalar()
        })?;
        if n_file != n_triangles_global {
            return Err(OutputError::Invalid {
                path: live,
                what: format!("it has {n_file} triangles, the restarted run {n_triangles_global}"),
            });
        }
        let steps_group = w.collective("opening /steps", || file.group("steps"))?;
        let n3 = 3 * n_triangles_global as usize;
        let (records, later) = w.collective("reading the steps", || {
            let mut records = Vec::new();
            for k in 0..keep {
                let name = k.to_string();
                if !steps_group.link_exists(&name) {
                    break;
                }
                let g = steps_group.group(&name)?;
                let mut r = StepRecord {
                    time: g.attr("time")?.read_scalar()?,
                    node: Vec::new(),
                    node_vectors: Vec::new(),
                    cell: Vec::new(),
                };
                for f in g.member_names()? {
                    match g.dataset(&f)?.shape().as_slice() {
                        [m] if *m == n3 => r.node.push(f),
                        [m] if *m == n3 / 3 => r.cell.push(f),
                        [m, c @ (2 | 3)] if *m == n3 => r.node_vectors.push((f, *c)),
                        _ => {}
                    }
                }
                records.push(r);
            }
            let mut later: Vec<String> = steps_group
                .member_names()?
                .into_iter()
                .filter(|m| m.parse::<usize>().map_or(true, |k| k >= keep))
                .collect();
            later.sort();
            Ok((records, later))
        })?;
        if records.len() < keep {
            return Err(OutputError::Invalid {
                path: live,
                what: format!(
                    "it has {} complete output steps, the checkpoint needs {keep}",
                    records.len()
                ),
            });
        }
        w.collective("dropping the steps after the checkpoint", || {
            for m in &later {
                steps_group.unlink(m)?;
            }
            // what `finish` or the caller added at the root (`/time`, tables) goes too
            for m in file.member_names()? {
                if m != "mesh" && m != "steps" {
                    file.unlink(&m)?;
                }
            }
            if file.attr_names()?.iter().any(|a| a == "n_steps") {
                file.delete_attr("n_steps")?;
            }
            Ok(())
        })?;
        w.steps = records;
        w.open_state(file, steps_group)?;
        w.publish()?;
        Ok(w)
    }

    /// Validation, agreement and the transfer plan shared by [`create_full`] and [`reopen`].
    ///
    /// [`create_full`]: Self::create_full
    /// [`reopen`]: Self::reopen
    fn prepare(
        comm: &SimpleCommunicator,
        path: &Path,
        n_triangles_global: u64,
        owned_triangles: &[u64],
        mesh: Option<(&[[f64; 2]], &[u32])>,
        strategy: WriteStrategy,
        index: bool,
    ) -> Result<Self, OutputError> {
        let comm = comm.duplicate();
        let rank = comm.rank();
        let path = path.to_path_buf();
        let live = live_path(&path);

        // Local validation, then one agreement (also on the arguments that must be equal).
        let n_owned = owned_triangles.len();
        let n_ranks = comm.size() as u64;
        let max_block = n_triangles_global.div_ceil(n_ranks.max(1));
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
        } else if mesh.is_some_and(|(xy, _)| xy.len() != 3 * n_owned) {
            problem = Some(format!(
                "node_xy has {} points, expected 3 x {n_owned} owned triangles",
                mesh.map_or(0, |m| m.0.len())
            ));
        } else if mesh.is_some_and(|(_, r)| r.len() != n_owned) {
            problem = Some(format!(
                "triangle_region has {} entries, expected {n_owned}",
                mesh.map_or(0, |m| m.1.len())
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
        } else if 9 * (n_owned as u64).max(max_block) > Count::MAX as u64 {
            problem = Some("too many triangles per rank for 32-bit MPI counts".into());
        }
        let mut h = FNV_START;
        fnv(&mut h, &n_triangles_global.to_le_bytes());
        fnv(&mut h, path.as_os_str().as_encoded_bytes());
        fnv(&mut h, format!("{strategy:?}").as_bytes());
        Self::agree_on(&comm, &live, "checking the arguments", problem, h)?;

        // Exact partition check (and the redistribution plan): every triangle once.
        let plan = Exchange::plan(&comm, n_triangles_global, owned_triangles);
        let (plan, problem) = match plan {
            Ok(p) => (Some(p), None),
            Err(e) => (None, Some(e)),
        };
        Self::agree_on(&comm, &live, "checking the partition", problem, 0)?;
        let owned_runs = runs_of(owned_triangles);
        let mut max_runs = 0u64;
        comm.all_reduce_into(
            &(owned_runs.len() as u64),
            &mut max_runs,
            SystemOperation::max(),
        );
        let redistribute = match strategy {
            WriteStrategy::Direct => false,
            WriteStrategy::Redistribute => true,
            WriteStrategy::Auto => max_runs > AUTO_DIRECT_MAX_RUNS as u64,
        };
        let (exchange, file_runs) = if redistribute {
            let lo = block_start(n_triangles_global, n_ranks, rank as u64);
            let hi = block_start(n_triangles_global, n_ranks, rank as u64 + 1);
            (plan, vec![(lo, hi - lo)])
        } else {
            (None, owned_runs)
        };
        Ok(FieldWriter {
            h5: None,
            comm,
            path,
            live,
            index,
            n_tri: n_triangles_global,
            n_owned,
            exchange,
            file_runs,
            steps: Vec::new(),
            stats: Cell::new(IoModeStats::default()),
        })
    }

    /// The dataspaces and the transfer property list of an open file (collective).
    fn open_state(&mut self, file: File, steps_group: Group) -> Result<(), OutputError> {
        let n = self.n_tri;
        let runs = &self.file_runs;
        let state = self.collective("creating the dataspaces", || {
            Ok(H5State {
                cell: Shape::per_triangle(n, runs, 1, None)?,
                node: Shape::per_triangle(n, runs, 3, None)?,
                node_vec: Shape::per_triangle(n, runs, 3, Some(2))?,
                node_vec3: Shape::per_triangle(n, runs, 3, Some(3))?,
                tri: Shape::per_triangle(n, runs, 1, Some(3))?,
                dxpl: collective_dxpl()?,
                steps_group,
                file,
            })
        })?;
        self.h5 = Some(state);
        Ok(())
    }

    /// Collective: flushes the file (valid on disk from here) and, with an index, rank 0
    /// rewrites the partial XDMF atomically with the steps written so far.
    fn publish(&self) -> Result<(), OutputError> {
        self.collective("flushing the file", || self.state().file.flush())?;
        if !self.index {
            return Ok(());
        }
        self.on_root("writing the partial XDMF index", || {
            let text = temporal_xdmf(&self.xdmf_mesh(&self.live), &self.xdmf_steps());
            write_bytes_atomic(&xdmf_path_for(&self.live), text.as_bytes()).map(|_| ())
        })
    }

    /// Collective: runs the file operation `f` on rank 0 only and lets every rank know how it
    /// went.
    fn on_root(
        &self,
        what: &str,
        f: impl FnOnce() -> Result<(), OutputError>,
    ) -> Result<(), OutputError> {
        let r = match self.comm.rank() {
            0 => f(),
            _ => Ok(()),
        };
        agree(&self.comm, &self.live, r, what)
    }

    /// Collective. Appends output step `k = n_steps()` at `time` with node scalar fields (3
    /// values per owned triangle, owned order), cell scalar fields (1 per owned triangle) and
    /// node vector fields (3 `[x, y]` per owned triangle, written with a third component 0,
    /// see the module documentation). Names: `[A-Za-z0-9_.+-]`, unique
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
        for n in [node_fields.len(), cell_fields.len(), node_vectors.len()] {
            fnv(&mut h, &n.to_le_bytes());
        }
        for name in &names {
            fnv(&mut h, name.as_bytes());
            fnv(&mut h, &[0]);
        }
        Self::agree_on(
            &self.comm,
            &self.live,
            &format!("checking step {k}"),
            problem,
            h,
        )?;

        let group = self.collective(&format!("creating /steps/{k}"), || {
            let g = self.state().steps_group.create_group(&k.to_string())?;
            g.new_attr::<f64>().create("time")?.write_scalar(&time)?;
            Ok(g)
        })?;
        for (name, values) in node_fields {
            self.write_dataset(&group, name, Which::Node, values)?;
        }
        for (name, values) in cell_fields {
            self.write_dataset(&group, name, Which::Cell, values)?;
        }
        for (name, values) in node_vectors {
            let xyz: Vec<f64> = values.iter().flat_map(|&[x, y]| [x, y, 0.0]).collect();
            self.write_dataset(&group, name, Which::NodeVec3, &xyz)?;
        }
        self.steps.push(StepRecord {
            time,
            node: node_fields.iter().map(|(n, _)| n.to_string()).collect(),
            node_vectors: node_vectors
                .iter()
                .map(|(n, _)| (n.to_string(), 3))
                .collect(),
            cell: cell_fields.iter().map(|(n, _)| n.to_string()).collect(),
        });
        self.publish()
    }

    /// Writes a small table `/<name>` of `cols` columns (f64 [rows, cols]) whose rows rank 0
    /// holds (the crack event list, say); other ranks pass `&[]`. Collective.
    pub fn write_root_table(
        &mut self,
        name: &str,
        cols: u64,
        rows: &[f64],
    ) -> Result<(), OutputError> {
        self.write_root(name, Some(cols), rows)
    }

    /// Writes `/<name>`, u8 [len], from rank 0's `bytes` (text: a JSON record, a case file);
    /// other ranks pass `&[]`. Collective.
    pub fn write_root_bytes(&mut self, name: &str, bytes: &[u8]) -> Result<(), OutputError> {
        self.write_root(name, None, bytes)
    }

    fn write_root<T: Native>(
        &mut self,
        name: &str,
        cols: Option<u64>,
        rows: &[T],
    ) -> Result<(), OutputError> {
        let is_root = self.comm.rank() == 0;
        let ncol = cols.unwrap_or(1);
        let mut n_rows = if is_root { rows.len() as u64 / ncol } else { 0 };
        self.comm.process_at_rank(0).broadcast_into(&mut n_rows);
        let shape = self.collective(&format!("preparing /{name}"), || {
            Shape::root_only(n_rows, cols, is_root)
        })?;
        let dims: Vec<hsize_t> = match cols {
            Some(c) => vec![n_rows, c],
            None => vec![n_rows],
        };
        let d = self.create_dataset::<T>(&self.state().file, name, &dims)?;
        if n_rows > 0 {
            let mine: &[T] = if is_root {
                &rows[..(n_rows * ncol) as usize]
            } else {
                &[]
            };
            self.write_with(&d, &shape, mine, &format!("/{name}"))?;
        }
        Ok(())
    }

    /// Collective. Writes this rank's node values (3 per owned triangle) as `/<name>` [3N]
    /// at the root of the file (checkpoint state, not a step).
    pub fn write_node_dataset(&mut self, name: &str, values: &[f64]) -> Result<(), OutputError> {
        assert_eq!(
            values.len(),
            3 * self.n_owned,
            "{name}: 3 values per owned triangle"
        );
        self.write_dataset(&self.state().file, name, Which::Node, values)
    }

    /// Collective. Writes this rank's cell values (1 per owned triangle) as `/<name>` [N].
    pub fn write_cell_dataset(&mut self, name: &str, values: &[f64]) -> Result<(), OutputError> {
        assert_eq!(
            values.len(),
            self.n_owned,
            "{name}: 1 value per owned triangle"
        );
        self.write_dataset(&self.state().file, name, Which::Cell, values)
    }

    /// Collective. Writes `/time`, closes the file and commits the run's pair (see the
    /// module documentation): the HDF5 file becomes `path`, its index
    /// [`xdmf_path_for`]`(path)` (written atomically by rank 0; none without an index).
    /// Returns the XDMF path (the HDF5 path without an index). On failure the partial pair
    /// stays as it was and no earlier complete output is touched.
    pub fn finish(mut self) -> Result<PathBuf, OutputError> {
        self.close()?;
        // All ranks have closed the file (the agreement in `close` is a barrier). Rank 0
        // commits.
        let xdmf_path = xdmf_path_for(&self.path);
        self.on_root("committing the file", || self.commit(&xdmf_path))?;
        Ok(if self.index {
            xdmf_path
        } else {
            self.path.clone()
        })
    }

    /// Collective. Writes `/time` and closes the file, leaving the partial pair (the state
    /// of an interrupted run that a restart continues with [`reopen`](Self::reopen)).
    /// Returns the partial XDMF path.
    pub fn close_partial(mut self) -> Result<PathBuf, OutputError> {
        self.close()?;
        Ok(xdmf_path_for(&self.live))
    }

    /// Rank 0: the renames that turn the closed partial pair into the final one, then the
    /// single grid beside it (no instant has an index naming a file or dataset not there).
    fn commit(&self, xdmf_path: &Path) -> Result<(), OutputError> {
        let io = |path: &Path, what: &str| {
            let path = path.to_path_buf();
            let what = what.to_string();
            move |source| OutputError::Io { path, what, source }
        };
        let rename = |from: &Path, to: &Path| {
            std::fs::rename(from, to)
                .map_err(io(to, &format!("renaming {} onto it", from.display())))
        };
        if !self.index {
            return rename(&self.live, &self.path);
        }
        let mesh = self.xdmf_mesh(&self.path);
        let steps = self.xdmf_steps();
        let text = temporal_xdmf(&mesh, &steps);
        let xguard = TempFileGuard::new(xdmf_path);
        write_new(xguard.temp_path(), text.as_bytes())?;
        let single = mesh_xdmf_path_for(&self.path);
        remove_if_present(&xdmf_path_for(&self.live))
            .map_err(io(&xdmf_path_for(&self.live), "removing the partial index"))?;
        remove_if_present(xdmf_path).map_err(io(xdmf_path, "removing the previous index"))?;
        // (the previous run's single grid names datasets of the file about to be replaced)
        remove_if_present(&single).map_err(io(&single, "removing the previous single grid"))?;
        rename(&self.live, &self.path)?;
        xguard.commit()?;
        // the single grid for meshio.read, once the file it names is in place
        write_bytes_atomic(&single, single_grid_xdmf(&mesh, steps.last()).as_bytes()).map(|_| ())
    }

    /// Collective: `/time`, attribute `n_steps`, and the file closed.
    fn close(&mut self) -> Result<(), OutputError> {
        let n_steps = self.steps.len() as u64;
        let times: Vec<f64> = self.steps.iter().map(|s| s.time).collect();
        let is_root = self.comm.rank() == 0;
        let time_shape = self.collective("preparing /time", || {
            Shape::root_only(n_steps, None, is_root)
        })?;
        let d = self.create_dataset::<f64>(&self.state().file, "time", &[n_steps])?;
        if n_steps > 0 {
            // (A zero-sized contiguous dataset has no storage to write to.)
            let mine: &[f64] = if is_root { &times } else { &[] };
            self.write_with(&d, &time_shape, mine, "/time")?;
        }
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
                node_vec3,
                tri,
                dxpl,
                steps_group,
                file,
            } = state;
            drop((cell, node, node_vec, node_vec3, tri, dxpl, steps_group));
            file.close()
        })
    }

    /// Number of steps written so far.
    pub fn n_steps(&self) -> usize {
        self.steps.len()
    }

    /// The final HDF5 path (the file is written as `<path>.tmp` until `finish`).
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The strategy in use (`Direct` or `Redistribute`; `Auto` resolved at `create`).
    pub fn strategy(&self) -> WriteStrategy {
        if self.exchange.is_some() {
            WriteStrategy::Redistribute
        } else {
            WriteStrategy::Direct
        }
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
        let r = op().map_err(|source| OutputError::Hdf5 {
            path: self.live.clone(),
            what: what.to_string(),
            source,
        });
        agree(&self.comm, &self.live, r, what)
    }

    fn create_dataset<T: hdf5::H5Type>(
        &self,
        group: &Group,
        name: &str,
        dims: &[hsize_t],
    ) -> Result<Dataset, OutputError> {
        let shape: Vec<usize> = dims.iter().map(|&d| d as usize).collect();
        self.collective(&format!("creating dataset {name}"), || {
            let d = group
                .new_dataset::<T>()
                .no_chunk()
                .fill_time(FillTime::Never)
                .obj_track_times(false)
                .shape(shape)
                .create(name)?;
            if let Some(u) = super::units::units_of(name) {
                set_string_attr(&d, "units", &[u], false)?;
            }
            Ok(d)
        })
    }

    /// Collective: sets string attributes on the object at `object` (a group or dataset
    /// path; "/" the file), replacing any of the same name. `list: true` writes each value
    /// list as a 1-D string array (also with one value), otherwise the first value as a
    /// scalar string. Values must be the same on all ranks.
    pub fn write_string_attrs(
        &mut self,
        object: &str,
        attrs: &[(&str, &[&str], bool)],
    ) -> Result<(), OutputError> {
        let file = &self.state().file;
        self.collective(&format!("writing attributes of {object}"), || {
            let loc: hdf5::Location = if object == "/" {
                (***file).clone()
            } else if let Ok(d) = file.dataset(object) {
                (**d).clone()
            } else {
                (*file.group(object)?).clone()
            };
            for (name, values, list) in attrs {
                set_string_attr(&loc, name, values, *list)?;
            }
            Ok(())
        })
    }

    /// Collective. Creates `group/name` with the global shape of `which` and writes this
    /// rank's `values` (owned order), redistributed first under `Redistribute`.
    fn write_dataset<T: Native>(
        &self,
        group: &Group,
        name: &str,
        which: Which,
        values: &[T],
    ) -> Result<(), OutputError> {
        let st = self.state();
        let shape = match which {
            Which::Cell => &st.cell,
            Which::Node => &st.node,
            Which::NodeVec => &st.node_vec,
            Which::NodeVec3 => &st.node_vec3,
            Which::Tri => &st.tri,
        };
        let what = format!("{}/{name}", group.name());
        let d = self.create_dataset::<T>(group, name, &shape.dims)?;
        match &self.exchange {
            Some(ex) => {
                let block = ex.to_block(&self.comm, values, which.per_triangle());
                self.write_with(&d, shape, &block, &what)
            }
            None => self.write_with(&d, shape, values, &what),
        }
    }

    /// The collective `H5Dwrite` of `values` into the selection of `shape` (the lengths were
    /// validated before, so a mismatch is a bug of this module).
    fn write_with<T: Native>(
        &self,
        d: &Dataset,
        shape: &Shape,
        values: &[T],
        what: &str,
    ) -> Result<(), OutputError> {
        assert_eq!(
            values.len(),
            shape.n_local,
            "{what}: buffer/selection mismatch"
        );
        let dxpl = self.state().dxpl.id;
        let (dset, mem_type, buf) = (d.id(), T::mem_type(), values.as_ptr().cast());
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

    /// The XDMF mesh section of an index for the HDF5 file `h5` (the live or the final name).
    fn xdmf_mesh(&self, h5: &Path) -> XdmfMesh {
        let h5_file = h5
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
                attributes.extend(
                    s.node_vectors
                        .iter()
                        .map(|(n, c)| attr(n, Center::Node, *c)),
                );
                attributes.extend(s.cell.iter().map(|n| attr(n, Center::Cell, 1)));
                XdmfStep {
                    time: s.time,
                    attributes,
                }
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hdf5_sys::h5s::{H5Sget_select_hyper_blocklist, H5Sget_select_hyper_nblocks};

    #[test]
    fn strided_grouping() {
        // Cyclic: one hyperslab.
        let g = strided_groups((0..1000u64).map(|i| (2 * i, 1)));
        assert_eq!(
            g,
            vec![Strided {
                start: 0,
                stride: 2,
                count: 1000,
                len: 1
            }]
        );
        // Irregular runs stay separate; empty blocks vanish.
        let g = strided_groups([(0, 3), (5, 0), (10, 3), (20, 2), (24, 2), (29, 2)].into_iter());
        assert_eq!(g.len(), 3, "{g:?}");
        assert_eq!(g.iter().map(|g| g.count * g.len).sum::<u64>(), 12);
        assert!(strided_groups(std::iter::empty()).is_empty());
    }

    /// The rows a selection covers (1-D space when `ncol` is `None`), from its block list.
    fn selected_rows(space: &Hid, ncol: Option<u64>) -> Vec<u64> {
        let rank = if ncol.is_some() { 2 } else { 1 };
        hdf5::sync::sync(|| unsafe {
            let nb = H5Sget_select_hyper_nblocks(space.id);
            assert!(nb >= 0);
            let mut buf = vec![0 as hsize_t; nb as usize * 2 * rank];
            assert!(H5Sget_select_hyper_blocklist(space.id, 0, nb as u64, buf.as_mut_ptr()) >= 0);
            let mut rows = Vec::new();
            for b in buf.chunks(2 * rank) {
                // [start..., end...] (inclusive corners)
                if let Some(c) = ncol {
                    assert_eq!((b[1], b[3]), (0, c - 1));
                }
                rows.extend(b[0]..=b[rank]);
            }
            rows.sort_unstable();
            rows
        })
    }

    #[test]
    fn selection_tree_covers_exactly_the_owned_rows() {
        // A pseudo-random owned set of 5000 of 12000 triangles (many irregular runs).
        let mut x: u64 = 12345;
        let owned: Vec<u64> = (0..12000u64)
            .filter(|_| {
                x = x
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                (x >> 33) % 12 < 5
            })
            .collect();
        let mut runs: Vec<(u64, u64)> = Vec::new();
        for &t in &owned {
            match runs.last_mut() {
                Some((a, len)) if *a + *len == t => *len += 1,
                _ => runs.push((t, 1)),
            }
        }
        assert!(runs.len() > 10 * SELECT_LEAF);
        for (rows_per_tri, cols) in [(1, None), (3, None), (3, Some(2)), (1, Some(3))] {
            let shape = Shape::per_triangle(12000, &runs, rows_per_tri, cols).unwrap();
            let want: Vec<u64> = owned
                .iter()
                .flat_map(|&t| rows_per_tri * t..rows_per_tri * (t + 1))
                .collect();
            assert_eq!(shape.n_local as u64, want.len() as u64 * cols.unwrap_or(1));
            assert_eq!(selected_rows(&shape.file_space, cols), want);
        }
        // Nothing owned: an empty selection.
        let shape = Shape::per_triangle(10, &[], 3, Some(2)).unwrap();
        assert_eq!(shape.n_local, 0);
        let n = hdf5::sync::sync(|| unsafe { H5Sget_select_npoints(shape.file_space.id) });
        assert_eq!(n, 0);
    }
}

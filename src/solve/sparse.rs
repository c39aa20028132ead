//! A distributed sparse linear system `A x = b` in PETSc: an AIJ matrix (block size 2 for the
//! mechanics, one block per node: x and y; 1 for heat, one temperature per node) whose rows are
//! split over the ranks in contiguous ranges, and a Krylov solver preconditioned by algebraic
//! multigrid: CG (GMRES for a matrix that is not symmetric, `use_gmres`) with GAMG (smoothed
//! aggregation, given the rigid-body modes of the nodes as near-null space, or GAMG's default
//! constant vector), built from the matrix itself or from a separate `P = A + extra blocks`
//! (`add_to_preconditioner`), unless `PETSC_OPTIONS` says otherwise under the system's prefix
//! (`-mech_pc_type hypre`, `-heat_ksp_rtol 1e-10`, ...), and a direct solver (MUMPS) for the
//! systems where the Krylov solve misses its tolerance or that are solved directly.
//!
//! Rows are PETSc's global numbers: rank r owns `first_row .. first_row + n_local`, in the
//! order the caller chose for its owned unknowns. The caller maps its own global ids onto
//! these numbers (and tells its ghosts through its halo); PETSc never sees a global id.
//!
//! The preconditioner is built at the first solve after an assembly and kept while the matrix
//! is not assembled again: a caller whose operator did not change solves again without
//! `zero`/`add`/`finish` and pays no multigrid set-up (`LinearResult::setup_s` says what it
//! paid).

use super::init::{check, ensure_initialized};
use super::petsc as p;
use crate::comm::Comm;
use mpi::raw::AsRaw;
use std::ffi::CString;

/// Tolerances of one linear solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinearSettings {
    /// Relative reduction of the preconditioned residual norm.
    pub rtol: f64,
    pub max_iterations: usize,
}

/// What one linear solve did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LinearResult {
    pub iterations: usize,
    pub converged: bool,
    /// PETSc's `KSPConvergedReason` (positive: converged).
    pub reason: i32,
    /// The last residual norm the Krylov method tested (its norm type: preconditioned unless
    /// `use_true_residual` was called) over `||b||`; 0 where `b = 0`.
    pub relative_residual: f64,
    /// Seconds spent building the preconditioner in this solve (`KSPSetUp`): ~0 where the
    /// matrix was not assembled again since the last solve.
    pub setup_s: f64,
}

/// An assembled distributed matrix with its solver and work vectors.
pub struct SparseSystem {
    mat: p::Mat,
    ksp: p::KSP,
    /// The direct solver (created on first use).
    direct: p::KSP,
    b: p::Vec,
    x: p::Vec,
    n_local: usize,
    first_row: usize,
    comm: mpi::ffi::MPI_Comm,
    /// Test the true residual `||b - A x||` (heat) rather than the preconditioned one.
    true_residual: bool,
    /// GMRES instead of CG (a matrix that is not symmetric: the mechanics' tangent).
    unsymmetric: bool,
    /// The matrix the preconditioner is built from where it differs from `mat` (`P = A +
    /// extra`, see `add_to_preconditioner`); null otherwise.
    pmat: p::Mat,
    /// Blocks for `P` only, added since the last assembly: rows, columns and values of each
    /// block, flattened, with `(rows, columns)` per block.
    extra_rows: Vec<i32>,
    extra_cols: Vec<i32>,
    extra_vals: Vec<f64>,
    extra_shape: Vec<(usize, usize)>,
    /// This assembly builds a separate `P` (the same on every rank).
    pmat_wanted: bool,
    /// Prefix of this system's PETSc options (`mech_`, `heat_`): `-mech_ksp_rtol`,
    /// `-mech_pc_type hypre`, `-mech_direct_pc_factor_mat_solver_type`, ...
    prefix: String,
}

impl SparseSystem {
    /// A symmetric system with `n_local` rows on this rank (a multiple of `block_size`, the
    /// unknowns per node: 2 for the mechanics, 1 for heat), `d_nnz[i]` / `o_nnz[i]` entries of
    /// local row i in this rank's / other ranks' columns, upper bounds (clipped to the
    /// columns there are; collective).
    pub fn new(
        comm: &Comm,
        block_size: usize,
        n_local: usize,
        d_nnz: &[i32],
        o_nnz: &[i32],
    ) -> Result<SparseSystem, String> {
        let c = comm
            .mpi()
            .ok_or("the PETSc solvers need the MPI communicator of the fdemtm binary")?
            .as_raw();
        ensure_initialized()?;
        assert!(
            d_nnz.len() == n_local
                && o_nnz.len() == n_local
                && block_size > 0
                && n_local.is_multiple_of(block_size)
        );
        let n = n_local as p::PetscInt;
        let mut s = SparseSystem {
            mat: std::ptr::null_mut(),
            ksp: std::ptr::null_mut(),
            direct: std::ptr::null_mut(),
            b: std::ptr::null_mut(),
            x: std::ptr::null_mut(),
            n_local,
            first_row: 0,
            comm: c,
            true_residual: false,
            unsymmetric: false,
            pmat: std::ptr::null_mut(),
            extra_rows: Vec::new(),
            extra_cols: Vec::new(),
            extra_vals: Vec::new(),
            extra_shape: Vec::new(),
            pmat_wanted: false,
            prefix: String::new(),
        };
        let aij = CString::new("aij").unwrap();
        unsafe {
            check(p::MatCreate(c, &mut s.mat), "MatCreate")?;
            check(p::MatSetSizes(s.mat, n, n, -1, -1), "MatSetSizes")?;
            check(p::MatSetType(s.mat, aij.as_ptr()), "MatSetType")?;
            check(
                p::MatSetBlockSize(s.mat, block_size as p::PetscInt),
                "MatSetBlockSize",
            )?;
            // counts are upper bounds (a contact partner may also be a joint partner): at most
            // the columns there are, which PETSc insists on
            let off = comm.sum_u64(n_local as u64) as usize - n_local;
            let d: Vec<p::PetscInt> = d_nnz
                .iter()
                .map(|&v| v.clamp(0, n_local as i32) as p::PetscInt)
                .collect();
            let o: Vec<p::PetscInt> = o_nnz
                .iter()
                .map(|&v| v.clamp(0, off as i32) as p::PetscInt)
                .collect();
            check(
                p::MatSeqAIJSetPreallocation(s.mat, 0, d.as_ptr()),
                "MatSeqAIJSetPreallocation",
            )?;
            check(
                p::MatMPIAIJSetPreallocation(s.mat, 0, d.as_ptr(), 0, o.as_ptr()),
                "MatMPIAIJSetPreallocation",
            )?;
            // rows are only ever set by their owner; a pattern change is tolerated
            check(
                p::MatSetOption(
                    s.mat,
                    p::MatOption_MAT_NO_OFF_PROC_ENTRIES,
                    p::PetscBool_PETSC_TRUE,
                ),
                "MatSetOption",
            )?;
            check(
                p::MatSetOption(
                    s.mat,
                    p::MatOption_MAT_NEW_NONZERO_ALLOCATION_ERR,
                    p::PetscBool_PETSC_FALSE,
                ),
                "MatSetOption",
            )?;
            let mut lo: p::PetscInt = 0;
            let mut hi: p::PetscInt = 0;
            check(
                p::MatGetOwnershipRange(s.mat, &mut lo, &mut hi),
                "MatGetOwnershipRange",
            )?;
            s.first_row = lo as usize;
            check(p::MatCreateVecs(s.mat, &mut s.x, &mut s.b), "MatCreateVecs")?;
        }
        Ok(s)
    }

    /// Lets `add` take rows of other ranks (PETSc sends them to their owner when the assembly
    /// ends): for operators summed from elements whose nodes are owned elsewhere (heat).
    pub fn allow_off_process_rows(&mut self) -> Result<(), String> {
        unsafe {
            check(
                p::MatSetOption(
                    self.mat,
                    p::MatOption_MAT_NO_OFF_PROC_ENTRIES,
                    p::PetscBool_PETSC_FALSE,
                ),
                "MatSetOption",
            )
        }
    }

    /// Makes the Krylov solve test the true residual, `||b - A x|| <= rtol ||b||`, instead of
    /// the preconditioned one (call before the first solve).
    pub fn use_true_residual(&mut self) {
        self.true_residual = true;
    }

    /// Sets the prefix of this system's PETSc options (call before the first solve), so that
    /// `PETSC_OPTIONS` can tune each system apart: `-mech_pc_type hypre` for the mechanics,
    /// `-heat_ksp_rtol 1e-10` for heat; the direct solver's options take `<prefix>direct_`.
    pub fn set_options_prefix(&mut self, prefix: &str) {
        self.prefix = prefix.into();
    }

    /// Solves by GMRES instead of CG (call before the first solve): for a matrix that is not
    /// symmetric.
    pub fn use_gmres(&mut self) {
        self.unsymmetric = true;
    }

    /// Adds a dense block (as `add`) to the matrix the preconditioner is built from, not to
    /// the operator: the Krylov method solves `A x = b` with the multigrid of `P = A + these
    /// blocks` (a floor on a nearly singular part of `A`). Collected until `end_assembly`.
    pub fn add_to_preconditioner(&mut self, rows: &[i32], cols: &[i32], vals: &[f64]) {
        debug_assert_eq!(vals.len(), rows.len() * cols.len());
        self.extra_rows.extend_from_slice(rows);
        self.extra_cols.extend_from_slice(cols);
        self.extra_vals.extend_from_slice(vals);
        self.extra_shape.push((rows.len(), cols.len()));
    }

    /// Whether the assembly under way builds a separate preconditioner matrix from the
    /// blocks of `add_to_preconditioner` (collective: the same value on every rank, e.g.
    /// `comm.any(has_blocks)`); without, the blocks are dropped and `P = A`.
    pub fn separate_preconditioner(&mut self, yes: bool) {
        self.pmat_wanted = yes;
    }

    /// PETSc's number of this rank's first row.
    pub fn first_row(&self) -> usize {
        self.first_row
    }

    /// Drops the Krylov solver and its preconditioner, so the next solve builds them afresh
    /// (the heat matrix after a change of step: GAMG's Chebyshev smoothers kept eigenvalue
    /// estimates of the old matrix and CG then met an indefinite preconditioner, measured on
    /// the adaptive transient strip).
    pub fn reset_solver(&mut self) {
        unsafe {
            if !self.ksp.is_null() {
                p::KSPDestroy(&mut self.ksp);
                self.ksp = std::ptr::null_mut();
            }
        }
    }

    /// How many times assemblies had to grow this rank's storage of the matrix since it was
    /// created (PETSc's `mallocs`: an entry outside the preallocated pattern; each costs a
    /// copy of the whole local matrix).
    pub fn pattern_growths(&self) -> Result<f64, String> {
        let mut info = std::mem::MaybeUninit::<p::MatInfo>::zeroed();
        unsafe {
            check(
                p::MatGetInfo(self.mat, p::MatInfoType_MAT_LOCAL, info.as_mut_ptr()),
                "MatGetInfo",
            )?;
            Ok(info.assume_init().mallocs)
        }
    }

    /// Zeroes the values (keeps the pattern) before a new assembly.
    pub fn zero(&mut self) -> Result<(), String> {
        unsafe { check(p::MatZeroEntries(self.mat), "MatZeroEntries") }
    }

    /// Adds a dense block: `vals[r * cols.len() + c]` to entry `(rows[r], cols[c])`; rows must
    /// be this rank's, a negative row or column is skipped.
    pub fn add(&mut self, rows: &[i32], cols: &[i32], vals: &[f64]) -> Result<(), String> {
        debug_assert_eq!(vals.len(), rows.len() * cols.len());
        // PetscInt is i32 in this build (32-bit indices): the slices go straight through
        let (r, c): (&[p::PetscInt], &[p::PetscInt]) = (rows, cols);
        unsafe {
            check(
                p::MatSetValues(
                    self.mat,
                    r.len() as p::PetscInt,
                    r.as_ptr(),
                    c.len() as p::PetscInt,
                    c.as_ptr(),
                    vals.as_ptr(),
                    p::InsertMode_ADD_VALUES,
                ),
                "MatSetValues",
            )
        }
    }

    /// Ends the assembly and gives the multigrid the rigid-body modes of the nodes at
    /// `coords` (x, y per local node, in row order) as near-null space (collective).
    pub fn finish(&mut self, coords: &[f64]) -> Result<(), String> {
        self.end_assembly(Some(coords))
    }

    /// Ends the assembly (collective). With `rigid_body_coords` (block size 2: x, y per local
    /// node, in row order) the multigrid gets the rigid-body modes as near-null space; without,
    /// GAMG keeps its default, the constant vector per block component (heat).
    pub fn end_assembly(&mut self, rigid_body_coords: Option<&[f64]>) -> Result<(), String> {
        unsafe {
            final_assembly(self.mat)?;
            self.assemble_preconditioner_matrix()?;
            let Some(coords) = rigid_body_coords else {
                return Ok(());
            };
            assert_eq!(coords.len(), self.n_local);
            let mut v: p::Vec = std::ptr::null_mut();
            check(
                p::VecCreateMPI(self.comm, self.n_local as p::PetscInt, -1, &mut v),
                "VecCreateMPI",
            )?;
            check(p::VecSetBlockSize(v, 2), "VecSetBlockSize")?;
            copy_in(v, coords)?;
            let mut nsp: p::MatNullSpace = std::ptr::null_mut();
            check(
                p::MatNullSpaceCreateRigidBody(v, &mut nsp),
                "MatNullSpaceCreateRigidBody",
            )?;
            check(p::MatSetNearNullSpace(self.mat, nsp), "MatSetNearNullSpace")?;
            if !self.pmat.is_null() {
                check(
                    p::MatSetNearNullSpace(self.pmat, nsp),
                    "MatSetNearNullSpace",
                )?;
            }
            check(p::MatNullSpaceDestroy(&mut nsp), "MatNullSpaceDestroy")?;
            check(p::VecDestroy(&mut v), "VecDestroy")?;
        }
        Ok(())
    }

    /// `P = A + extra` from the blocks of `add_to_preconditioner` (a copy of `A`) where
    /// `separate_preconditioner(true)` was called for this assembly (collective: on every rank,
    /// also those without blocks of their own); `P = A` otherwise.
    fn assemble_preconditioner_matrix(&mut self) -> Result<(), String> {
        let any = self.pmat_wanted;
        unsafe {
            if !self.pmat.is_null() {
                check(p::MatDestroy(&mut self.pmat), "MatDestroy")?;
            }
            if !any {
                self.extra_rows.clear();
                self.extra_cols.clear();
                self.extra_vals.clear();
                self.extra_shape.clear();
                return Ok(());
            }
            check(
                p::MatDuplicate(
                    self.mat,
                    p::MatDuplicateOption_MAT_COPY_VALUES,
                    &mut self.pmat,
                ),
                "MatDuplicate",
            )?;
            check(
                p::MatSetOption(
                    self.pmat,
                    p::MatOption_MAT_NEW_NONZERO_ALLOCATION_ERR,
                    p::PetscBool_PETSC_FALSE,
                ),
                "MatSetOption",
            )?;
            let (mut r0, mut c0, mut v0) = (0usize, 0usize, 0usize);
            for &(nr, nc) in &self.extra_shape {
                check(
                    p::MatSetValues(
                        self.pmat,
                        nr as p::PetscInt,
                        self.extra_rows[r0..].as_ptr(),
                        nc as p::PetscInt,
                        self.extra_cols[c0..].as_ptr(),
                        self.extra_vals[v0..].as_ptr(),
                        p::InsertMode_ADD_VALUES,
                    ),
                    "MatSetValues",
                )?;
                (r0, c0, v0) = (r0 + nr, c0 + nc, v0 + nr * nc);
            }
            final_assembly(self.pmat)?;
        }
        self.extra_rows.clear();
        self.extra_cols.clear();
        self.extra_vals.clear();
        self.extra_shape.clear();
        Ok(())
    }

    /// Solves `A x = rhs` from a zero guess (collective); the preconditioner is built from the
    /// matrix as assembled last (kept from the previous solve if it was not assembled since).
    pub fn solve(
        &mut self,
        rhs: &[f64],
        sol: &mut [f64],
        settings: LinearSettings,
    ) -> Result<LinearResult, String> {
        self.solve_with_guess(rhs, sol, settings, false)
    }

    /// As `solve`, starting from the guess in `sol` where `guess` is set (else from zero).
    pub fn solve_with_guess(
        &mut self,
        rhs: &[f64],
        sol: &mut [f64],
        settings: LinearSettings,
        guess: bool,
    ) -> Result<LinearResult, String> {
        assert!(rhs.len() == self.n_local && sol.len() == self.n_local);
        unsafe {
            if self.ksp.is_null() {
                let krylov = CString::new(if self.unsymmetric { "gmres" } else { "cg" }).unwrap();
                let gamg = CString::new("gamg").unwrap();
                check(p::KSPCreate(self.comm, &mut self.ksp), "KSPCreate")?;
                let prefix = CString::new(self.prefix.as_str()).unwrap();
                check(
                    p::KSPSetOptionsPrefix(self.ksp, prefix.as_ptr()),
                    "KSPSetOptionsPrefix",
                )?;
                check(p::KSPSetType(self.ksp, krylov.as_ptr()), "KSPSetType")?;
                let mut pc: p::PC = std::ptr::null_mut();
                check(p::KSPGetPC(self.ksp, &mut pc), "KSPGetPC")?;
                check(p::PCSetType(pc, gamg.as_ptr()), "PCSetType")?;
                // drop weak couplings (damaged joints) from the aggregation graph, so that
                // aggregates do not straddle cracks
                let mut threshold = [0.01 as p::PetscReal];
                check(
                    p::PCGAMGSetThreshold(pc, threshold.as_mut_ptr(), 1),
                    "PCGAMGSetThreshold",
                )?;
                if self.true_residual {
                    check(
                        p::KSPSetNormType(self.ksp, p::KSPNormType_KSP_NORM_UNPRECONDITIONED),
                        "KSPSetNormType",
                    )?;
                }
            }
            let pmat = if self.pmat.is_null() {
                self.mat
            } else {
                self.pmat
            };
            check(
                p::KSPSetOperators(self.ksp, self.mat, pmat),
                "KSPSetOperators",
            )?;
            check(
                p::KSPSetTolerances(
                    self.ksp,
                    settings.rtol,
                    -2.0,
                    -2.0,
                    settings.max_iterations as p::PetscInt,
                ),
                "KSPSetTolerances",
            )?;
            let flag = if guess {
                copy_in(self.x, sol)?;
                p::PetscBool_PETSC_TRUE
            } else {
                p::PetscBool_PETSC_FALSE
            };
            check(
                p::KSPSetInitialGuessNonzero(self.ksp, flag),
                "KSPSetInitialGuessNonzero",
            )?;
            check(p::KSPSetFromOptions(self.ksp), "KSPSetFromOptions")?;
            run_ksp(self.ksp, self.b, self.x, rhs, sol)
        }
    }

    /// Solves `A x = rhs` with a sparse direct factorisation (MUMPS, distributed LU) of the
    /// matrix as assembled last: the fallback where the Krylov solve misses its tolerance
    /// (collective). PETSc options for it take the prefix `<prefix>direct_`.
    pub fn solve_direct(&mut self, rhs: &[f64], sol: &mut [f64]) -> Result<LinearResult, String> {
        assert!(rhs.len() == self.n_local && sol.len() == self.n_local);
        unsafe {
            if self.direct.is_null() {
                let preonly = CString::new("preonly").unwrap();
                let lu = CString::new("lu").unwrap();
                let mumps = CString::new("mumps").unwrap();
                let prefix = CString::new(format!("{}direct_", self.prefix)).unwrap();
                check(p::KSPCreate(self.comm, &mut self.direct), "KSPCreate")?;
                check(
                    p::KSPSetOptionsPrefix(self.direct, prefix.as_ptr()),
                    "KSPSetOptionsPrefix",
                )?;
                check(p::KSPSetType(self.direct, preonly.as_ptr()), "KSPSetType")?;
                let mut pc: p::PC = std::ptr::null_mut();
                check(p::KSPGetPC(self.direct, &mut pc), "KSPGetPC")?;
                check(p::PCSetType(pc, lu.as_ptr()), "PCSetType")?;
                check(
                    p::PCFactorSetMatSolverType(pc, mumps.as_ptr()),
                    "PCFactorSetMatSolverType",
                )?;
            }
            check(
                p::KSPSetOperators(self.direct, self.mat, self.mat),
                "KSPSetOperators",
            )?;
            check(p::KSPSetFromOptions(self.direct), "KSPSetFromOptions")?;
            run_ksp(self.direct, self.b, self.x, rhs, sol)
        }
    }
}

/// Copies `rhs` into `b`, solves with `ksp` into `x` and copies it out to `sol`.
unsafe fn run_ksp(
    ksp: p::KSP,
    b: p::Vec,
    x: p::Vec,
    rhs: &[f64],
    sol: &mut [f64],
) -> Result<LinearResult, String> {
    copy_in(b, rhs)?;
    let t0 = std::time::Instant::now();
    check(p::KSPSetUp(ksp), "KSPSetUp")?;
    let setup_s = t0.elapsed().as_secs_f64();
    check(p::KSPSolve(ksp, b, x), "KSPSolve")?;
    let mut its: p::PetscInt = 0;
    check(
        p::KSPGetIterationNumber(ksp, &mut its),
        "KSPGetIterationNumber",
    )?;
    let mut reason: p::KSPConvergedReason = 0;
    check(
        p::KSPGetConvergedReason(ksp, &mut reason),
        "KSPGetConvergedReason",
    )?;
    let mut rnorm: p::PetscReal = 0.0;
    check(p::KSPGetResidualNorm(ksp, &mut rnorm), "KSPGetResidualNorm")?;
    let mut bnorm: p::PetscReal = 0.0;
    check(p::VecNorm(b, p::NormType_NORM_2, &mut bnorm), "VecNorm")?;
    copy_out(x, sol)?;
    Ok(LinearResult {
        iterations: its as usize,
        converged: (reason as i32) > 0,
        reason: reason as i32,
        relative_residual: if bnorm > 0.0 { rnorm / bnorm } else { 0.0 },
        setup_s,
    })
}

/// Ends the assembly of `m` (collective).
unsafe fn final_assembly(m: p::Mat) -> Result<(), String> {
    check(
        p::MatAssemblyBegin(m, p::MatAssemblyType_MAT_FINAL_ASSEMBLY),
        "MatAssemblyBegin",
    )?;
    check(
        p::MatAssemblyEnd(m, p::MatAssemblyType_MAT_FINAL_ASSEMBLY),
        "MatAssemblyEnd",
    )
}

unsafe fn copy_in(v: p::Vec, src: &[f64]) -> Result<(), String> {
    let mut a: *mut p::PetscScalar = std::ptr::null_mut();
    check(p::VecGetArray(v, &mut a), "VecGetArray")?;
    std::slice::from_raw_parts_mut(a, src.len()).copy_from_slice(src);
    check(p::VecRestoreArray(v, &mut a), "VecRestoreArray")
}

unsafe fn copy_out(v: p::Vec, dst: &mut [f64]) -> Result<(), String> {
    let mut a: *const p::PetscScalar = std::ptr::null();
    check(p::VecGetArrayRead(v, &mut a), "VecGetArrayRead")?;
    dst.copy_from_slice(std::slice::from_raw_parts(a, dst.len()));
    check(p::VecRestoreArrayRead(v, &mut a), "VecRestoreArrayRead")
}

impl Drop for SparseSystem {
    fn drop(&mut self) {
        unsafe {
            if !self.ksp.is_null() {
                p::KSPDestroy(&mut self.ksp);
            }
            if !self.direct.is_null() {
                p::KSPDestroy(&mut self.direct);
            }
            if !self.b.is_null() {
                p::VecDestroy(&mut self.b);
            }
            if !self.x.is_null() {
                p::VecDestroy(&mut self.x);
            }
            if !self.mat.is_null() {
                p::MatDestroy(&mut self.mat);
            }
            if !self.pmat.is_null() {
                p::MatDestroy(&mut self.pmat);
            }
        }
    }
}

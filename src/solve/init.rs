//! Starting and ending PETSc. PETSc starts on the first solve that needs it (after MPI is up:
//! it then uses MPI_COMM_WORLD and does not own MPI) and must end before MPI does: the binary
//! calls `finalize` before it drops the MPI universe. PETSc's signal handlers are turned off
//! (our own error reporting stays in charge); options come from the `PETSC_OPTIONS`
//! environment variable (e.g. `-mech_pc_type hypre`, `-heat_ksp_monitor`: each system has its
//! prefix), read by `KSPSetFromOptions`.

use super::petsc as p;
use std::ffi::CString;
use std::sync::Mutex;

static STATE: Mutex<bool> = Mutex::new(false);

/// Turns a PETSc error code into an error naming the call.
pub(crate) fn check(code: p::PetscErrorCode, what: &str) -> Result<(), String> {
    if code == 0 {
        Ok(())
    } else {
        Err(format!("PETSc: {what} failed with error code {code}"))
    }
}

/// Starts PETSc once per process (MPI must be initialised).
pub(crate) fn ensure_initialized() -> Result<(), String> {
    let mut up = STATE.lock().map_err(|_| "PETSc state poisoned")?;
    if *up {
        return Ok(());
    }
    let mut flag = 0;
    unsafe { mpi::ffi::MPI_Initialized(&mut flag) };
    if flag == 0 {
        return Err("PETSc needs MPI to be initialised first (run the fdemtm binary)".into());
    }
    let opt = CString::new("-no_signal_handler").unwrap();
    unsafe {
        check(
            p::PetscOptionsSetValue(std::ptr::null_mut(), opt.as_ptr(), std::ptr::null()),
            "PetscOptionsSetValue",
        )?;
        check(p::PetscInitializeNoArguments(), "PetscInitialize")?;
    }
    *up = true;
    Ok(())
}

/// Ends PETSc if it was started (call before MPI finalises). Idempotent.
pub fn finalize() {
    if let Ok(mut up) = STATE.lock() {
        if *up {
            unsafe {
                p::PetscFinalize();
            }
            *up = false;
        }
    }
}

/// PETSc's version string (e.g. "Petsc Release Version 3.18.5").
pub fn petsc_version() -> String {
    let mut buf = vec![0 as std::os::raw::c_char; 256];
    unsafe {
        p::PetscGetVersion(buf.as_mut_ptr(), buf.len());
    }
    let bytes: Vec<u8> = buf
        .iter()
        .take_while(|&&c| c != 0)
        .map(|&c| c as u8)
        .collect();
    String::from_utf8_lossy(&bytes).into_owned()
}

//! Generates the PETSc bindings (KSP, PC, Mat, Vec: only what `src/solve/petsc.rs` uses) with
//! bindgen over the headers of Debian's `petsc-dev`, found by pkg-config (`PETSc.pc`), and
//! links `libpetsc`. MPI's types come from rsmpi (`mpi::ffi`), so a communicator passes
//! straight through: both are the same OpenMPI.

use std::env;
use std::path::PathBuf;

fn main() {
    println!("cargo:rerun-if-changed=src/solve/petsc_wrapper.h");
    let petsc = pkg_config::Config::new()
        .probe("PETSc")
        .unwrap_or_else(|e| {
            panic!(
                "PETSc not found by pkg-config ({e}): run scripts/setup (Debian package petsc-dev)"
            )
        });
    let mut clang_args: Vec<String> = petsc
        .include_paths
        .iter()
        .map(|p| format!("-I{}", p.display()))
        .collect();
    // mpi.h (OpenMPI), which petscsys.h includes
    if let Ok(mpi) = pkg_config::Config::new()
        .cargo_metadata(false)
        .probe("ompi-c")
    {
        clang_args.extend(
            mpi.include_paths
                .iter()
                .map(|p| format!("-I{}", p.display())),
        );
    }
    let bindings = bindgen::Builder::default()
        .header("src/solve/petsc_wrapper.h")
        .clang_args(&clang_args)
        .allowlist_function("(Petsc|Mat|Vec|KSP|PC)[A-Za-z]*")
        .allowlist_type("(Petsc|Mat|Vec|KSP|PC|Insert)[A-Za-z]*")
        .allowlist_var("(PETSC|MAT|KSP|PC|INSERT|ADD)_[A-Z_]*")
        .blocklist_type("MPI_.*|ompi_.*")
        .raw_line("#[allow(unused_imports)] use mpi::ffi::*;")
        .layout_tests(false)
        .generate_comments(false)
        .generate()
        .expect("bindgen over the PETSc headers");
    let out = PathBuf::from(env::var("OUT_DIR").unwrap()).join("petsc_bindings.rs");
    bindings
        .write_to_file(out)
        .expect("write the PETSc bindings");
}

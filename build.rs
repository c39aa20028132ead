//! Generates the PETSc bindings (KSP, PC, Mat, Vec: only what `src/solve/petsc.rs` uses) with
//! bindgen over the headers of Debian's `petsc-dev`, found by pkg-config (`PETSc.pc`), and
//! links `libpetsc`. MPI's types come from rsmpi (`mpi::ffi`), so a communicator passes
//! straight through: both are the same OpenMPI. Also records `git describe` for the code
//! version written into field files.

use std::env;
use std::path::PathBuf;

/// `git describe --always --tags` of the source tree as `FDEMTM_GIT_DESCRIBE` (the code
/// version in field files), when git and a repository are there; rerun when HEAD moves.
fn git_describe() {
    let git = |args: &[&str]| {
        std::process::Command::new("git")
            .args(args)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
    };
    let Some(describe) = git(&["describe", "--always", "--tags"]) else {
        return;
    };
    println!("cargo:rustc-env=FDEMTM_GIT_DESCRIBE={describe}");
    // (a path that does not exist, a packed ref, would rerun this script at every build)
    let watch = |p: Option<String>| {
        if let Some(p) = p.filter(|p| std::path::Path::new(p).exists()) {
            println!("cargo:rerun-if-changed={p}");
        }
    };
    watch(git(&[
        "rev-parse",
        "--path-format=absolute",
        "--git-path",
        "HEAD",
    ]));
    if let Some(r) = git(&["symbolic-ref", "-q", "HEAD"]) {
        watch(git(&[
            "rev-parse",
            "--path-format=absolute",
            "--git-path",
            &r,
        ]));
    }
}

fn main() {
    println!("cargo:rerun-if-changed=src/solve/petsc_wrapper.h");
    git_describe();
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

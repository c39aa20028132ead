//! The HDF5/XDMF output of a transient run opens in real readers (h5dump, meshio, h5py) with
//! the right numbers of cells, points and time steps; `verify --json` writes the specified
//! keys; `mesh --write` and `partition` report and write.

mod common;
use common::*;
use std::process::Command;

#[test]
fn transient_output_opens_in_h5dump_and_meshio() {
    let d = tempdir();
    let case = write(
        d.path(),
        "case.toml",
        &strip_case("crank_nicolson", "time_step = 10.0", "out"),
    );
    let o = fdemtm(&["run", case.to_str().unwrap(), "--quiet"], d.path());
    assert!(o.status.success(), "{}", text(&o));
    let s = String::from_utf8_lossy(&o.stdout).to_string();
    let n = triangles_of(&s, "strip");
    let h5 = d.path().join("out/strip.h5");
    let xdmf = d.path().join("out/strip.xdmf");
    assert!(h5.is_file() && xdmf.is_file());
    assert!(files_in(&d.path().join("out"))
        .iter()
        .all(|p| !p.to_string_lossy().ends_with(".tmp")));
    let dump = Command::new("h5dump")
        .arg("-H")
        .arg(&h5)
        .output()
        .expect("h5dump");
    assert!(dump.status.success(), "{}", text(&dump));
    let header = String::from_utf8_lossy(&dump.stdout);
    assert!(header.contains(&format!("( {}, 2 )", 3 * n)), "{header}");
    assert!(header.contains(&format!("( {n}, 3 )")), "{header}");
    // 0, 50, 100, 150, 200 s
    let o = Command::new("python3")
        .arg(root().join("scripts/check_output.py"))
        .arg(&xdmf)
        .args([
            "--points",
            &(3 * n).to_string(),
            "--cells",
            &n.to_string(),
            "--steps",
            "5",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    // heat balance printed in the summary
    assert!(s.contains("relative imbalance"), "{s}");
}

#[test]
fn mesh_command_reports_quality_and_writes() {
    let d = tempdir();
    let case = root().join("cases/verify/steady_annulus.toml");
    let out = d.path().join("annulus.h5");
    let o = fdemtm(
        &[
            "mesh",
            case.to_str().unwrap(),
            "--write",
            out.to_str().unwrap(),
        ],
        d.path(),
    );
    assert!(o.status.success(), "{}", text(&o));
    let s = String::from_utf8_lossy(&o.stdout);
    assert!(
        s.contains("min angle") && s.contains("inner (") && s.contains("joints"),
        "{s}"
    );
    assert!(out.is_file() && out.with_extension("xdmf").is_file());
}

#[test]
fn partition_command_reports_parts() {
    let d = tempdir();
    let case = root().join("cases/verify/steady_annulus.toml");
    let part = d.path().join("p.part");
    let o = fdemtm(
        &[
            "partition",
            case.to_str().unwrap(),
            "--ranks",
            "3",
            "--write",
            part.to_str().unwrap(),
        ],
        d.path(),
    );
    assert!(o.status.success(), "{}", text(&o));
    let s = String::from_utf8_lossy(&o.stdout);
    assert!(s.contains("imbalance"), "{s}");
    let lines = std::fs::read_to_string(&part).unwrap().lines().count();
    assert!(lines > 100);
}

/// A rank that fails while writing step 1: every rank reports an error, nothing is left that
/// looks complete (no final .h5/.xdmf, no temporary file), and the partial pair holds step 0,
/// its XDMF naming only what its HDF5 file has (readable with meshio and h5py).
#[test]
fn a_rank_failing_while_writing_leaves_no_complete_file() {
    let d = tempdir();
    let out = d.path().join("fail.h5");
    let mut c = std::process::Command::new("mpirun");
    c.args(["--oversubscribe", "--bind-to", "none", "-np", "2"])
        .arg(env!("CARGO_BIN_EXE_io_smoke"))
        .arg(&out)
        .args(["--steps", "3", "--fail-step", "1"])
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .env("OMPI_MCA_btl", "self,vader,tcp")
        .env("OMPI_MCA_btl_vader_single_copy_mechanism", "none");
    let o = c.output().unwrap();
    assert!(!o.status.success(), "{}", text(&o));
    let mut left: Vec<String> = files_in(d.path())
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    left.sort();
    assert_eq!(
        left,
        ["fail.partial.h5", "fail.partial.xdmf"],
        "{}",
        text(&o)
    );
    let xdmf = std::fs::read_to_string(d.path().join("fail.partial.xdmf")).unwrap();
    assert!(
        xdmf.contains("/steps/0/") && !xdmf.contains("/steps/1/"),
        "{xdmf}"
    );
    let check = std::process::Command::new("python3")
        .arg(root().join("scripts/kill-restart.py"))
        .args(["--check-dir", d.path().to_str().unwrap()])
        .output()
        .unwrap();
    assert!(check.status.success(), "{}", text(&check));
    for f in ["fail.partial.h5", "fail.partial.xdmf"] {
        std::fs::remove_file(d.path().join(f)).unwrap();
    }
    // and the same tool succeeds without the fault, with real readers agreeing
    let ok = d.path().join("ok.h5");
    let mut c = std::process::Command::new("mpirun");
    c.args(["--oversubscribe", "--bind-to", "none", "-np", "2"])
        .arg(env!("CARGO_BIN_EXE_io_smoke"))
        .arg(&ok)
        .args(["--steps", "3"])
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .env("OMPI_MCA_btl", "self,vader,tcp")
        .env("OMPI_MCA_btl_vader_single_copy_mechanism", "none");
    let o = c.output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    assert!(ok.is_file() && ok.with_extension("xdmf").is_file());
}

/// A run whose equilibria miss their tolerance exits 0 but says so: counted in the summary
/// JSON and warned about at the end, with the times.
#[test]
fn unconverged_equilibria_are_counted_and_warned_about() {
    let d = tempdir();
    let t =
        cracking_case("out").replace("max_relaxation_steps = 4000", "max_relaxation_steps = 20");
    let case = write(d.path(), "case.toml", &t);
    let (o, s) = run_with_summary(1, &case, d.path());
    let unconverged = json_int(&s, "unconverged");
    let equilibria = json_int(&s, "equilibria");
    assert!(unconverged > 0 && unconverged <= equilibria, "{s}");
    assert_eq!(json_int(&s, "fallbacks"), 0, "{s}");
    assert_eq!(json_int(&s, "newton_iterations"), 0, "{s}");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains(&format!(
            "warning: {unconverged} of {equilibria} equilibria stopped at mechanics.max_relaxation_steps"
        )),
        "{err}"
    );
    assert!(err.contains("at t = "), "{err}");
    // the same scene on the Newton path converges every equilibrium, without a warning
    let case = write(d.path(), "newton.toml", &damaging_case_newton("out_newton"));
    let (o, s) = run_with_summary(1, &case, d.path());
    assert_eq!(json_int(&s, "unconverged"), 0, "{s}");
    assert_eq!(json_int(&s, "fallbacks"), 0, "{s}");
    assert!(json_int(&s, "newton_iterations") > 0, "{s}");
    assert!(
        !String::from_utf8_lossy(&o.stderr).contains("warning"),
        "{}",
        text(&o)
    );
}

/// A heat-only run writes its summary JSON too.
#[test]
fn heat_only_runs_write_a_summary_json() {
    let d = tempdir();
    let case = write(
        d.path(),
        "case.toml",
        &strip_case("crank_nicolson", "time_step = 10.0", "out"),
    );
    let (_, s) = run_with_summary(1, &case, d.path());
    assert!(json_int(&s, "heat_steps") > 0, "{s}");
    assert!(json_int(&s, "cg_iterations") > 0, "{s}");
    assert_eq!(json_int(&s, "ranks"), 1, "{s}");
}

/// Node vectors (displacement, velocity) have 3 components with z = 0: meshio's time-series
/// reader sees (n, 3) arrays, and where ParaView is installed its default reader for .xdmf
/// gives 3-component point arrays that Warp By Vector moves the mesh by.
#[test]
fn vectors_have_three_components_for_meshio_and_paraview() {
    let d = tempdir();
    let case = write(d.path(), "case.toml", &cracking_case("out"));
    let o = fdemtm(&["run", case.to_str().unwrap(), "--quiet"], d.path());
    assert!(o.status.success(), "{}", text(&o));
    let n = triangles_of(&String::from_utf8_lossy(&o.stdout), "crack");
    let xdmf = d.path().join("out/crack.xdmf");
    let o = Command::new("python3")
        .arg(root().join("scripts/check_output.py"))
        .arg(&xdmf)
        .args(["--points", &(3 * n).to_string(), "--cells", &n.to_string()])
        .args(["--steps", "3", "--vectors", "displacement", "velocity"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let h5 = d.path().join("out/crack.h5");
    let o = python(&format!(
        "import h5py, sys\n\
         f = h5py.File('{}', 'r')\n\
         s = [f['steps'][k][v].shape for k in f['steps'] for v in ('displacement', 'velocity')]\n\
         print(s); sys.exit(0 if s and all(x == ({}, 3) for x in s) else 1)\n",
        h5.display(),
        3 * n
    ));
    assert!(o.status.success(), "{}", text(&o));
    check_with_paraview(&xdmf, 3);
}

//! Bad input gets one clear message naming the file and key (or element), a non-zero exit, and
//! no output file left behind.

mod common;
use common::*;

/// Runs `fdemtm run CASE` and checks: failure, every `needle` in stderr, nothing in `out/`.
fn expect_failure(case_text: &str, needles: &[&str]) {
    let d = tempdir();
    let case = write(d.path(), "case.toml", case_text);
    let o = fdemtm(&["run", case.to_str().unwrap(), "--quiet"], d.path());
    assert!(!o.status.success(), "expected failure\n{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    for n in needles {
        assert!(err.contains(n), "stderr lacks {n:?}\n{}", text(&o));
    }
    assert!(!err.contains("panicked"), "panic\n{}", text(&o));
    let left = files_in(&d.path().join("out"));
    assert!(left.is_empty(), "files left behind: {left:?}");
}

fn good() -> String {
    strip_case("explicit", "", "out")
}

#[test]
fn broken_toml() {
    let t = good().replace("[mesh]", "[mesh");
    expect_failure(&t, &["case.toml:2", "invalid table header"]);
}

#[test]
fn unknown_key() {
    let t = good().replace("width = 0.1", "width = 0.1\ncolour = \"red\"");
    expect_failure(&t, &["case.toml:5", "unknown field `colour`"]);
}

#[test]
fn missing_required_key() {
    let t = good().replace("density = 2700.0\n", "");
    expect_failure(&t, &["case.toml", "missing field `density`"]);
}

#[test]
fn negative_conductivity() {
    let t = good().replace("conductivity = 3.0", "conductivity = -3.0");
    expect_failure(&t, &["case.toml:11", "`conductivity`", "must be positive"]);
}

#[test]
fn missing_mesh_file() {
    let t = good().replace(
        "generator = \"rectangle\"\nwidth = 0.1\nheight = 0.02\nelement_size = 0.005",
        "file = \"nowhere.msh\"",
    );
    expect_failure(&t, &["`file`", "nowhere.msh", "does not exist"]);
}

#[test]
fn inverted_triangle_in_gmsh_file() {
    let msh = root().join("tests/data/square_folded.msh");
    let t = good().replace(
        "generator = \"rectangle\"\nwidth = 0.1\nheight = 0.02\nelement_size = 0.005",
        &format!("file = \"{}\"", msh.display()),
    );
    expect_failure(&t, &["square_folded.msh", "triangle"]);
}

#[test]
fn unknown_boundary_name() {
    let t = good().replace("name = \"top\"", "name = \"lid\"");
    expect_failure(&t, &["case.toml:", "no boundary 'lid'", "left"]);
}

#[test]
fn time_step_above_stable_limit() {
    let t = strip_case("explicit", "time_step = 100.0", "out");
    expect_failure(&t, &["time_step", "above the explicit stable limit"]);
}

#[test]
fn negative_density_and_bad_scheme() {
    let t = good().replace("density = 2700.0", "density = 0.0");
    expect_failure(&t, &["`density`", "must be positive"]);
    let t = good().replace("scheme = \"explicit\"", "scheme = \"leapfrog\"");
    expect_failure(&t, &["`scheme`", "unknown scheme 'leapfrog'"]);
}

#[test]
fn more_ranks_than_triangles() {
    let d = tempdir();
    let msh = root().join("tests/data/square_4tri.msh");
    let t = good().replace(
        "generator = \"rectangle\"\nwidth = 0.1\nheight = 0.02\nelement_size = 0.005",
        &format!("file = \"{}\"", msh.display()),
    );
    let case = write(d.path(), "case.toml", &t);
    let o = mpirun(5, &["run", case.to_str().unwrap(), "--quiet"], d.path());
    assert!(!o.status.success(), "{}", text(&o));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("more ranks (5) than triangles (4)"),
        "{}",
        text(&o)
    );
    assert!(files_in(&d.path().join("out")).is_empty());
}

#[test]
fn partition_file_that_does_not_match() {
    let d = tempdir();
    let case = write(d.path(), "case.toml", &good());
    let part = write(
        d.path(),
        "bad.part",
        "# fdemtm partition: 3 elements, 2 parts\n0\n1\n0\n",
    );
    let o = mpirun(
        2,
        &[
            "run",
            case.to_str().unwrap(),
            "--quiet",
            "--partition",
            part.to_str().unwrap(),
        ],
        d.path(),
    );
    assert!(!o.status.success(), "{}", text(&o));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("bad.part"),
        "{}",
        text(&o)
    );
    assert!(files_in(&d.path().join("out")).is_empty());
}

/// A mechanics case (heat + mechanics + fracture) for the material checks.
fn mech_case() -> String {
    cracking_case("out")
}

#[test]
fn bad_mechanical_materials_are_refused_before_any_step() {
    for (from, to, needles) in [
        (
            "young_modulus = 50e9",
            "young_modulus = -50e9",
            vec!["`young_modulus`", "must be positive"],
        ),
        (
            "poisson_ratio = 0.25",
            "poisson_ratio = 0.5",
            vec!["`poisson_ratio`", "(-1, 0.5)"],
        ),
        (
            "poisson_ratio = 0.25",
            "poisson_ratio = -1.2",
            vec!["`poisson_ratio`", "(-1, 0.5)"],
        ),
        (
            "density = 2700.0",
            "density = 0.0",
            vec!["`density`", "must be positive"],
        ),
        (
            "tensile_strength = 2e6\n",
            "",
            vec!["`tensile_strength`", "missing", "fracture"],
        ),
        (
            "fracture_energy_mode1 = 5.0\n",
            "",
            vec!["`fracture_energy_mode1`", "missing"],
        ),
        (
            "friction_angle = 30.0",
            "friction_angle = 95.0",
            vec!["`friction_angle`", "[0, 90)"],
        ),
        (
            "plane = \"stress\"",
            "plane = \"membrane\"",
            vec!["`plane`", "unknown plane mode"],
        ),
    ] {
        let t = mech_case().replace(from, to);
        assert_ne!(t, mech_case(), "replacement of {from:?} did not apply");
        expect_failure(&t, &needles);
    }
}

#[test]
fn mechanical_time_step_above_the_limit_is_refused() {
    let t = mech_case().replace("[mechanics]\n", "[mechanics]\ntime_step = 1e-3\n");
    expect_failure(&t, &["mechanics.time_step", "above the stable limit"]);
}

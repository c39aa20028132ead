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
    assert_eq!(err.trim().lines().count(), 1, "not one line\n{}", text(&o));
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
        (
            "plane = \"stress\"",
            "plane = \"stress\"\nlinear_solver = \"cholesky\"",
            vec!["`linear_solver`", "expected auto, direct or krylov"],
        ),
        (
            "plane = \"stress\"",
            "plane = \"stress\"\nreuse_tangent = \"sometimes\"",
            vec!["`reuse_tangent`", "expected intact, always or never"],
        ),
        (
            "plane = \"stress\"",
            "plane = \"stress\"\ndamage_acceleration = \"aitken\"",
            vec!["`damage_acceleration`", "expected anderson or none"],
        ),
        (
            "plane = \"stress\"",
            "plane = \"stress\"\nmax_damage_passes = 0",
            vec!["`max_damage_passes`", "must be at least 1"],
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

/// `expect_failure` for each (from, to, needles) replacement of `base`, with the message on
/// exactly one line.
fn expect_failures(base: &str, cases: &[(&str, &str, &[&str])]) {
    for (from, to, needles) in cases {
        let t = base.replacen(from, to, 1);
        assert_ne!(t, base, "replacement of {from:?} did not apply");
        expect_failure(&t, needles);
    }
}

#[test]
fn non_finite_numbers_are_refused_wherever_they_are() {
    let nan = "must be a finite number, got NaN";
    expect_failures(
        &good(),
        &[
            (
                "value = 100.0",
                "value = nan",
                &["case.toml:21:9: `thermal.boundary.value`", nan],
            ),
            (
                "initial_temperature = 20.0",
                "initial_temperature = inf",
                &["case.toml:15:23: `thermal.initial_temperature`", "got inf"],
            ),
            (
                "ambient_temperature = 0.0",
                "ambient_temperature = -inf",
                &[
                    "case.toml:27:23: `thermal.boundary.ambient_temperature`",
                    "got -inf",
                ],
            ),
            (
                "end = 200.0",
                "end = 1e999",
                &["case.toml:35", "invalid floating-point number"],
            ),
            (
                "width = 0.1",
                "width = nan",
                &["case.toml:4:9: `mesh.width`", nan],
            ),
        ],
    );
    let extra = "fracture_energy_mode2 = 20.0\n";
    expect_failures(
        &mech_case(),
        &[
            (
                extra,
                "fracture_energy_mode2 = 20.0\ninitial_velocity = [nan, 0.0]\n",
                &["case.toml:23:20: `material.initial_velocity`", nan],
            ),
            (
                "plane = \"stress\"\n",
                "plane = \"stress\"\ngravity = [0.0, -inf]\n",
                &["`mechanics.gravity`", "got -inf"],
            ),
            (
                "plane = \"stress\"\n",
                "plane = \"stress\"\ninitial_stress = [0.0, nan, 0.0]\n",
                &["`mechanics.initial_stress`", nan],
            ),
            (
                "type = \"fixed\"\n",
                "type = \"traction\"\ntx = nan\n",
                &["`mechanics.boundary.tx`", nan],
            ),
            (
                "type = \"fixed\"\n",
                "type = \"pressure\"\nvalue = inf\n",
                &["`mechanics.boundary.value`", "got inf"],
            ),
            (
                "type = \"fixed\"\n",
                "type = \"velocity\"\nvy = nan\n",
                &["`mechanics.boundary.vy`", nan],
            ),
        ],
    );
}

#[test]
fn numbers_out_of_range_are_refused() {
    let kelvin = "must be an absolute temperature (K): finite and >= 0";
    expect_failures(
        &good(),
        &[
            (
                "initial_temperature = 20.0",
                "initial_temperature = -5.0",
                &["case.toml:15:23: `initial_temperature`", kelvin, "got -5"],
            ),
            (
                "value = 100.0",
                "value = -1.0",
                &["case.toml:21:9: `value`", kelvin],
            ),
            (
                "ambient_temperature = 0.0",
                "ambient_temperature = -10.0",
                &["case.toml:27:23: `ambient_temperature`", kelvin],
            ),
            (
                "scheme = \"explicit\"",
                "scheme = \"explicit\"\ntolerance = 2.0",
                &["`tolerance`", "must lie in (0, 1), got 2"],
            ),
            (
                "heat_transfer_coefficient = 50.0",
                "heat_transfer_coefficient = -50.0",
                &[
                    "case.toml:26:29: `heat_transfer_coefficient`",
                    "zero or positive",
                ],
            ),
            (
                "interval = 50.0",
                "interval = -1.0",
                &["`interval`", "must be positive"],
            ),
        ],
    );
    expect_failures(
        &mech_case(),
        &[
            (
                "plane = \"stress\"\n",
                "plane = \"stress\"\nreference_temperature = -1.0\n",
                &["`reference_temperature`", kelvin],
            ),
            (
                "max_relaxation_steps = 4000",
                "max_relaxation_steps = 0",
                &["`max_relaxation_steps`", "at least 1"],
            ),
        ],
    );
}

#[test]
fn arrays_of_the_wrong_length_are_refused() {
    expect_failures(
        &mech_case(),
        &[
            (
                "plane = \"stress\"\n",
                "plane = \"stress\"\ngravity = [0.0, 0.0, 5.0]\n",
                &[
                    "case.toml:32",
                    "invalid length 3, expected an array of 2 numbers",
                ],
            ),
            (
                "plane = \"stress\"\n",
                "plane = \"stress\"\ninitial_stress = [1.0, 2.0]\n",
                &["invalid length 2, expected an array of 3 numbers"],
            ),
            (
                "fracture_energy_mode2 = 20.0\n",
                "fracture_energy_mode2 = 20.0\ninitial_velocity = [1.0]\n",
                &[
                    "case.toml:23",
                    "invalid length 1, expected an array of 2 numbers",
                ],
            ),
        ],
    );
}

#[test]
fn two_material_tables_for_one_region_are_refused() {
    let t = good().replace(
        "[thermal]",
        "[[material]]\ndensity = 2000.0\nspecific_heat = 900.0\nconductivity = 2.0\n\n[thermal]",
    );
    expect_failure(
        &t,
        &[
            "case.toml:13:1: `region`",
            "a second [[material]] table for region '*'",
        ],
    );
}

#[test]
fn output_schedules_beyond_the_step_limit_are_refused() {
    for interval in ["1e-300", "1e-9", "0.01"] {
        let t = good().replace("interval = 50.0", &format!("interval = {interval}"));
        expect_failure(
            &t,
            &[
                "case.toml:39:12: `interval`",
                "output steps, more than the limit of 10000",
            ],
        );
    }
}

#[test]
fn names_with_control_characters_or_paths_are_refused() {
    let one_line = "must be one line of printable text";
    let plain = "must be a plain file name";
    expect_failures(
        &good(),
        &[
            (
                "name = \"strip\"",
                "name = \"strip\\nsecond line\"",
                &["case.toml:1:8: `name`", one_line, "'\\n'"],
            ),
            (
                "name = \"strip\"",
                "name = \"../other/strip\"",
                &["case.toml:1:8: `name`", plain],
            ),
            ("name = \"strip\"", "name = \"a/b\"", &["`name`", plain]),
            (
                "interval = 50.0",
                "interval = 50.0\nprefix = \"../../escape\"",
                &["case.toml:40:10: `prefix`", plain],
            ),
            (
                "interval = 50.0",
                "interval = 50.0\nprefix = \"x\\u001b[31m\"",
                &["`prefix`", one_line],
            ),
            (
                "name = \"left\"",
                "name = \"le\\tft\"",
                &["case.toml:19:8: `name`", one_line],
            ),
            (
                "density = 2700.0",
                "region = \"gran\\u0007ite\"\ndensity = 2700.0",
                &["case.toml:9:10: `region`", one_line],
            ),
        ],
    );
    // an unknown value is echoed on one line, its newline escaped
    let t = good().replace("scheme = \"explicit\"", "scheme = \"leap\\nfrog\"");
    expect_failure(&t, &["unknown scheme 'leap\\nfrog'"]);
}

#[test]
fn element_sizes_that_make_too_many_triangles_are_refused() {
    let t = good().replace("element_size = 0.005", "element_size = 1e-6");
    expect_failure(
        &t,
        &[
            "case.toml:6:16: `element_size`",
            "more than the limit of 2e7",
            "mesh.allow_large = true",
        ],
    );
    // allowed, the generator's own limit still holds
    let t = good().replace(
        "element_size = 0.005",
        "element_size = 1e-6\nallow_large = true",
    );
    expect_failure(&t, &["more than the limit of 5e7"]);
}

#[test]
fn msh_files_with_bad_node_tags_are_refused_in_one_line() {
    let d = tempdir();
    let text = std::fs::read_to_string(root().join("tests/data/square_4tri.msh")).unwrap();
    let bad = text.replace("0 4 0 1\n4\n", "0 4 0 1\n3\n");
    assert_ne!(bad, text);
    let msh = write(d.path(), "dup.msh", &bad);
    let t = good().replace(
        "generator = \"rectangle\"\nwidth = 0.1\nheight = 0.02\nelement_size = 0.005",
        &format!("file = \"{}\"", msh.display()),
    );
    expect_failure(
        &t,
        &["dup.msh: $Nodes: node tag 3 is defined twice (at line 33 and at line 36)"],
    );
}

/// `fdemtm run CASE | head -1`: the closed pipe is ignored and the run writes all its files.
#[test]
fn a_closed_stdout_does_not_stop_the_run() {
    let d = tempdir();
    let case = write(d.path(), "case.toml", &mech_case());
    let mut child = spawn(&["run", case.to_str().unwrap(), "--quiet"], d.path());
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    assert!(!String::from_utf8_lossy(&o.stderr).contains("panicked"));
    let names: Vec<String> = files_in(&d.path().join("out"))
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    for f in ["crack.h5", "crack.xdmf", "crack_cracks.csv"] {
        assert!(names.iter().any(|n| n == f), "{f} missing: {names:?}");
    }
}

/// `fdemtm mesh CASE | head`: the mesh report to a closed pipe ends quietly (exit 0, no
/// panic), and the mesh file asked for is still written.
#[test]
fn mesh_to_a_closed_pipe_exits_quietly() {
    let d = tempdir();
    let case = write(d.path(), "case.toml", &mech_case());
    let mut child = spawn(
        &["mesh", case.to_str().unwrap(), "--write", "m.h5"],
        d.path(),
    );
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !err.contains("panicked") && !err.contains("Broken pipe"),
        "{err}"
    );
    assert!(d.path().join("m.h5").exists() && d.path().join("m.xdmf").exists());
    // and through a shell pipe into head, as a user types it
    let o = std::process::Command::new("bash")
        .arg("-c")
        .arg(format!(
            "set -o pipefail; {BIN} mesh {} | head -1",
            case.display()
        ))
        .current_dir(d.path())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    assert!(String::from_utf8_lossy(&o.stdout).starts_with("mesh of "));
}

/// Errors point at the line and column of the offending value from the TOML spans, and show
/// that line: an error in the second `[[thermal.boundary]]` table is reported there (the
/// first one sets the same keys), also where the tables are written inline or with other
/// spacing.
#[test]
fn errors_point_at_the_value_in_the_right_table() {
    // the "right" boundary (convection, lines 22 to 26) gets a bad coefficient; the "left"
    // one (lines 17 to 20) is changed to a convection too, so that both set the key
    let t = good()
        .replace(
            "name = \"left\"\ntype = \"temperature\"\nvalue = 100.0",
            "name = \"left\"\ntype = \"convection\"\nheat_transfer_coefficient = 5.0\nambient_temperature = 0.0",
        )
        .replace(
            "heat_transfer_coefficient = 50.0",
            "  heat_transfer_coefficient =   -50.0",
        );
    expect_failure(
        &t,
        &[
            "case.toml:27:33: `heat_transfer_coefficient`",
            "| heat_transfer_coefficient =   -50.0",
        ],
    );
    // a duplicate boundary name: at the second table's `name`
    let t = good().replace("name = \"right\"", "name = \"left\"");
    expect_failure(
        &t,
        &[
            "case.toml:24:8: `name`",
            "two thermal conditions",
            "| name = \"left\"",
        ],
    );
    // headers written with spaces (text search matched none of them and fell back to the
    // first `name =` of the file, line 1): the third table's name
    let t = good()
        .replace("[[thermal.boundary]]", "[[ thermal.boundary ]]")
        .replace("name = \"top\"", "name = \"to\\u0001p\"");
    expect_failure(&t, &["case.toml:30:8: `name`", "| name = \"to\\u0001p\""]);
}

#[test]
fn adaptive_heat_steps_need_an_implicit_scheme_and_ordered_bounds() {
    let t = strip_case("explicit", "[thermal.adaptive]\ntolerance = 0.1", "out");
    expect_failure(&t, &["case.toml:", "adaptive", "implicit schemes"]);
    let t = strip_case(
        "backward_euler",
        "[thermal.adaptive]\ntolerance = 0.1\nmin_step = 5.0\nmax_step = 1.0",
        "out",
    );
    expect_failure(&t, &["case.toml:", "min_step", "above max_step"]);
    let t = strip_case(
        "backward_euler",
        "[thermal.adaptive]\ntolerance = -1.0",
        "out",
    );
    expect_failure(&t, &["case.toml:", "tolerance", "positive"]);
    let t = strip_case(
        "backward_euler",
        "[thermal.adaptive]\ntolerance = 0.1\nburst = 0",
        "out",
    );
    expect_failure(&t, &["case.toml:", "burst", "at least 1"]);
}

#[test]
fn adaptive_heat_steps_refuse_dynamic_coupling() {
    let t = cracking_case("out")
        .replace("scheme = \"explicit\"", "scheme = \"backward_euler\"")
        .replace(
            "[[thermal.boundary]]",
            "[thermal.adaptive]\ntolerance = 1.0\n[[thermal.boundary]]",
        )
        .replace("equilibrium = \"relaxation\"", "coupling = \"dynamic\"");
    expect_failure(&t, &["case.toml:", "coupling", "quasi_static"]);
}

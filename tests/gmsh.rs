//! The Gmsh example from the README: `cases/gmsh_plate.geo` meshed by `gmsh -2` (when gmsh is
//! installed; skipped with a message when not) and run with `cases/gmsh_plate.toml` from the
//! .geo to the crack pattern; the same plate drawn in millimetres and scaled by
//! `Mesh.ScalingFactor` gives the same mesh, unscaled it is 1000 times larger; a .geo whose
//! physical groups have no surface is refused with the `Mesh.SaveAll` hint.

mod common;
use common::*;
use std::path::Path;
use std::process::Command;

fn have_gmsh() -> bool {
    let ok = Command::new("gmsh").arg("--version").output().is_ok();
    if !ok {
        println!("skipped: gmsh is not installed (apt-get install gmsh)");
    }
    ok
}

/// `gmsh -2 GEO -o MSH EXTRA...` in `dir`.
fn mesh(dir: &Path, geo: &str, msh: &str, extra: &[&str]) {
    let o = Command::new("gmsh")
        .args(["-2", geo, "-o", msh])
        .args(extra)
        .current_dir(dir)
        .output()
        .expect("gmsh");
    assert!(o.status.success(), "{}", text(&o));
}

/// The example as a user runs it: the case finds the mesh beside it (a path relative to the
/// case file, the run started elsewhere), its boundaries (left, bottom, hole) and region
/// (granite) come from the physical groups, and the plate cracks.
#[test]
fn the_gmsh_example_runs_from_geo_to_cracks() {
    if !have_gmsh() {
        return;
    }
    let d = tempdir();
    let cases = d.path().join("cases");
    std::fs::create_dir(&cases).unwrap();
    for f in ["gmsh_plate.geo", "gmsh_plate.toml"] {
        std::fs::copy(root().join("cases").join(f), cases.join(f)).unwrap();
    }
    mesh(
        d.path(),
        "cases/gmsh_plate.geo",
        "cases/gmsh_plate.msh",
        &[],
    );
    let o = fdemtm(
        &["run", "cases/gmsh_plate.toml", "--output-dir", "out"],
        d.path(),
    );
    assert!(o.status.success(), "{}", text(&o));
    let s = String::from_utf8_lossy(&o.stdout).to_string();
    let n = triangles_of(&s, "gmsh_plate");
    assert!(crack_events_of(&s) > 0, "{s}");
    assert_same_fields(&d.path().join("out/gmsh_plate.xdmf"), n, 3, &[]);
}

/// Coordinates are metres: the plate drawn in mm is 1000 times larger unless Gmsh scales it
/// (`-setnumber Mesh.ScalingFactor 0.001`, the README's advice), which gives the metre mesh
/// (to Gmsh's round-off: the edge lengths within 1 %).
#[test]
fn a_plate_drawn_in_millimetres_needs_the_scaling_factor() {
    if !have_gmsh() {
        return;
    }
    let d = tempdir();
    let geo = std::fs::read_to_string(root().join("cases/gmsh_plate.geo")).unwrap();
    let mm = geo.replace("h = 1.25e-3;", "h = 1.25;").replace(
        "W = 0.02; H = 0.01; R = 0.0025;",
        "W = 20; H = 10; R = 2.5;",
    );
    assert_ne!(mm, geo, "the example's sizes changed: update this test");
    write(d.path(), "m.geo", &geo);
    write(d.path(), "mm.geo", &mm);
    mesh(d.path(), "m.geo", "m.msh", &[]);
    mesh(d.path(), "mm.geo", "mm.msh", &[]);
    mesh(
        d.path(),
        "mm.geo",
        "scaled.msh",
        &["-setnumber", "Mesh.ScalingFactor", "0.001"],
    );
    let stats = |msh: &str| {
        let case = std::fs::read_to_string(root().join("cases/gmsh_plate.toml"))
            .unwrap()
            .replace("gmsh_plate.msh", msh);
        let c = write(d.path(), &format!("{msh}.toml"), &case);
        let o = fdemtm(&["mesh", c.to_str().unwrap()], d.path());
        assert!(o.status.success(), "{}", text(&o));
        let s = String::from_utf8_lossy(&o.stdout).to_string();
        let edges = s
            .split("edge length ")
            .nth(1)
            .and_then(|r| r.split(" (").next())
            .unwrap_or_else(|| panic!("{s}"))
            .to_string();
        edges
    };
    let (m, mm, scaled) = (stats("m.msh"), stats("mm.msh"), stats("scaled.msh"));
    // shortest and longest edge (Gmsh's meshing round-off moves a node or two)
    let lengths = |e: &str| -> Vec<f64> {
        e.trim_end_matches(" m")
            .split(" .. ")
            .map(|x| x.parse().unwrap())
            .collect()
    };
    for ((a, b), c) in lengths(&m).iter().zip(lengths(&scaled)).zip(lengths(&mm)) {
        assert!((b / a - 1.0).abs() < 0.01, "metres {m}, scaled {scaled}");
        assert!(
            (c / a / 1000.0 - 1.0).abs() < 0.01,
            "metres {m}, unscaled mm {mm}"
        );
    }
}

/// Physical curves but no physical surface: Gmsh saves no triangles, and the error says why.
#[test]
fn physical_groups_without_a_surface_are_refused_with_a_hint() {
    if !have_gmsh() {
        return;
    }
    let d = tempdir();
    let geo = std::fs::read_to_string(root().join("cases/gmsh_plate.geo")).unwrap();
    let i = geo
        .find("Physical Surface")
        .expect("the example has a physical surface");
    write(d.path(), "p.geo", &geo[..i]);
    mesh(d.path(), "p.geo", "gmsh_plate.msh", &[]);
    std::fs::copy(
        root().join("cases/gmsh_plate.toml"),
        d.path().join("case.toml"),
    )
    .unwrap();
    let o = fdemtm(&["run", "case.toml", "--quiet"], d.path());
    assert!(!o.status.success(), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("no 3-node triangles") && err.contains("Mesh.SaveAll = 1"),
        "{err}"
    );
    assert_eq!(err.trim().lines().count(), 1, "{err}");
}

//! Dynamic coupling advances the heat every so many mechanical steps (its own step, up to the
//! explicit limit, from the divisors of 100), not at every wave step: on a heated strip the
//! temperatures of the coupled run equal those of the same heat run alone at that step, the
//! summary says the interval, and the run is bitwise the same on 1 and 2 ranks.

mod common;

use common::*;

fn strip(physics_mechanics: bool, heat_step: &str, out: &str) -> String {
    let mechanics = match physics_mechanics {
        true => {
            "[mechanics]\nplane = \"stress\"\ncoupling = \"dynamic\"\ndamping = 0.0\n\
             [[mechanics.boundary]]\nname = \"bottom\"\ntype = \"fixed\"\n"
        }
        false => "",
    };
    format!(
        r#"name = "dyn"
[physics]
thermal = true
mechanics = {physics_mechanics}
[mesh]
generator = "rectangle"
width = 0.02
height = 0.01
element_size = 0.0025
[[material]]
density = 2700.0
specific_heat = 800.0
conductivity = 3.0
young_modulus = 50e9
poisson_ratio = 0.25
thermal_expansion = 1e-5
[thermal]
scheme = "explicit"
initial_temperature = 293.15
time_step = {heat_step}
[[thermal.boundary]]
name = "left"
type = "temperature"
value = 593.15
{mechanics}[time]
end = 2e-4
[output]
directory = "{out}"
interval = 1e-4
"#
    )
}

#[test]
fn heat_advances_every_hundred_wave_steps() {
    let dir = tempdir();
    let case = write(dir.path(), "dyn.toml", &strip(true, "2e-5", "out1"));
    let (_, s) = run_with_summary(1, &case, dir.path());
    // the explicit heat limit (~0.4 s) is far above 100 wave steps (~1e-6 s): the cap
    assert_eq!(json_int(&s, "heat_interval"), 100, "{s}");
    let steps = json_int(&s, "explicit_steps");
    assert!(steps > 10_000, "{s}");
    let heat_step = json_f64(&s, "thermal_time_step");
    // the same heat alone, at the coupled run's heat step
    let heat = write(
        dir.path(),
        "heat.toml",
        &strip(false, &format!("{heat_step:e}"), "out_heat"),
    );
    let o = fdemtm(&["run", heat.to_str().unwrap(), "--quiet"], dir.path());
    assert!(o.status.success(), "{}", text(&o));
    let py = format!(
        r#"
import h5py, numpy as np
a = h5py.File("{a}", "r"); b = h5py.File("{b}", "r")
for s in ("1", "2"):
    ta = a["steps/" + s + "/temperature"][:]; tb = b["steps/" + s + "/temperature"][:]
    rise = (ta - 293.15).max()
    assert rise > 100.0, rise
    d = np.abs(ta - tb).max()
    assert d < 1e-6, (s, d)
    print(s, d)
"#,
        a = dir.path().join("out1/dyn.h5").display(),
        b = dir.path().join("out_heat/dyn.h5").display(),
    );
    let o = python(&py);
    assert!(o.status.success(), "{}", text(&o));
    // 2 ranks: the same numbers, bitwise
    let case2 = write(dir.path(), "dyn2.toml", &strip(true, "2e-5", "out2"));
    let (_, s2) = run_with_summary(2, &case2, dir.path());
    assert_eq!(json_int(&s2, "explicit_steps"), steps);
    let triangles = json_int(&s, "triangles") as usize;
    assert_same_fields(
        &dir.path().join("out2/dyn.xdmf"),
        triangles,
        3,
        &[&dir.path().join("out1/dyn.xdmf")],
    );
}

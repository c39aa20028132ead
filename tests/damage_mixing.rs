//! Anderson acceleration of the damage passes (`mechanics.damage_acceleration`): on the
//! softening plate of `damaging_case_newton` (joints damaged up to ~0.8, none broken) at a
//! tight damage tolerance it settles in fewer than half the plain passes, on a total damage
//! within 3% of theirs, with every equilibrium converged.

mod common;

use common::*;

/// The softening plate with `damage_acceleration` and a damage tolerance of 1e-4 (the plain
/// passes contract slowly there: 359 passes against 116 mixed, measured).
fn case(out: &str, acceleration: &str) -> String {
    damaging_case_newton(out).replace(
        "residual_tolerance = 1e-6\n",
        &format!(
            "residual_tolerance = 1e-6\ndamage_tolerance = 1e-4\nmax_damage_passes = 2000\n\
             damage_acceleration = \"{acceleration}\"\n"
        ),
    )
}

/// Total damage of the last output (the damage field summed over the triangles).
fn total_damage(h5: &std::path::Path) -> f64 {
    let script = format!(
        "import h5py\n\
         s = h5py.File('{}', 'r')['steps']\n\
         k = sorted(s, key=int)[-1]\n\
         print(float(s[k]['damage'][()].sum()))\n",
        h5.display()
    );
    python_ok(&script).trim().parse().expect("a number")
}

#[test]
fn mixed_damage_passes_settle_faster_on_the_same_damage() {
    let d = tempdir();
    let mut runs = Vec::new();
    for acc in ["none", "anderson"] {
        let out = format!("out_{acc}");
        let c = write(d.path(), &format!("{acc}.toml"), &case(&out, acc));
        let (o, s) = run_with_summary(1, &c, d.path());
        assert!(o.status.success(), "{}", text(&o));
        assert_eq!(json_int(&s, "unconverged"), 0, "{s}");
        assert_eq!(json_int(&s, "fallbacks"), 0, "{s}");
        assert_eq!(json_int(&s, "crack_events"), 0, "{s}");
        let damage = total_damage(&d.path().join(&out).join("crack.h5"));
        runs.push((
            json_int(&s, "damage_passes"),
            json_int(&s, "mixed_passes"),
            damage,
        ));
    }
    let [(plain, plain_mixed, d_plain), (mixed, n_mixed, d_mixed)] = runs[..] else {
        unreachable!()
    };
    assert_eq!(plain_mixed, 0);
    assert!(n_mixed > 0, "no pass was mixed");
    assert!(
        2 * mixed < plain,
        "{mixed} passes mixed against {plain} plain"
    );
    assert!(d_plain > 5.0, "the plate is not damaged: {d_plain}");
    assert!(
        (d_mixed - d_plain).abs() <= 0.03 * d_plain,
        "total damage {d_mixed} mixed against {d_plain} plain"
    );
}

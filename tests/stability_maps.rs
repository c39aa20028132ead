//! Stability maps where the methods fail (issue 12 item 3): the joint and contact penalty map
//! and the snap-back map, each case run through `fdemtm verify --only NAME --json` and its
//! rows' values asserted against what the theory predicts (src/verify/penalty_map.rs,
//! src/verify/snap_back.rs); and the brittle bar run by `fdemtm run` with few damage passes,
//! whose fallback to the relaxation is counted in the summary and warned about.

mod common;
use common::*;
use serde_json::Value;

/// `fdemtm verify --cases cases/verify --only NAME --json F` (one rank): the rows, all of
/// which must pass.
fn verify_rows(name: &str) -> Vec<Value> {
    let d = tempdir();
    let json = d.path().join("rows.json");
    let cases = root().join("cases/verify");
    let o = fdemtm(
        &[
            "verify",
            "--cases",
            cases.to_str().unwrap(),
            "--only",
            name,
            "--json",
            json.to_str().unwrap(),
        ],
        d.path(),
    );
    assert!(o.status.success(), "{}", text(&o));
    let rows: Vec<Value> = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert!(!rows.is_empty());
    for r in &rows {
        assert_eq!(r["case"], name, "{r}");
        assert_eq!(r["pass"], Value::Bool(true), "{r}");
    }
    rows
}

/// The value of the one row whose check contains every one of `parts`.
fn value(rows: &[Value], parts: &[&str]) -> f64 {
    let hits: Vec<&Value> = rows
        .iter()
        .filter(|r| {
            parts
                .iter()
                .all(|p| r["check"].as_str().unwrap().contains(p))
        })
        .collect();
    assert_eq!(hits.len(), 1, "{parts:?}: {hits:?}");
    hits[0]["value"].as_f64().unwrap()
}

#[test]
fn joint_penalty_map_modulus_deficit_falls_as_one_over_p_and_the_step_guard_is_safe() {
    let rows = verify_rows("penalty_map_joint");
    let factors = [1.0, 10.0, 100.0, 1000.0, 10000.0];
    let deficit: Vec<f64> = factors
        .iter()
        .map(|f| value(&rows, &[&format!("p = {f} E: E / E_app - 1")]))
        .collect();
    let limit: Vec<f64> = factors
        .iter()
        .map(|f| value(&rows, &[&format!("p = {f} E: measured limit")]))
        .collect();
    // the deficit c1 E / p: falls every decade, by 10 within 3% at the largest (c1 ~ 1.77)
    for w in deficit.windows(2) {
        assert!(w[1] < w[0] && w[1] > 0.0, "{deficit:?}");
    }
    for (k, f) in factors.iter().enumerate().skip(2).take(2) {
        let c1 = deficit[k] * f;
        assert!((c1 / 1.765 - 1.0).abs() < 0.01, "c1 at {f} E: {c1}");
    }
    // at 10^4 E the deficit is near what the residual tolerance resolves (1.73e-4 here)
    assert!((deficit[4] * 1e4 / 1.765 - 1.0).abs() < 0.3, "{deficit:?}");
    let slope = (deficit[3] / deficit[2]).log10();
    assert!((slope + 1.0).abs() < 2e-2, "deficit slope {slope}");
    // E_app -> E
    assert!(value(&rows, &["(the largest): |E_app / E - 1|"]) < 1e-3);
    // the limit falls as p^-1/2 once the joints dominate
    let slope = (limit[4] / limit[3]).log10();
    assert!((slope + 0.5).abs() < 2e-2, "limit slope {slope}");
    assert!(value(&rows, &["slope of the measured limit", "1000 E .. 10000 E"]) < 2e-2);
    assert!(value(&rows, &["slope of E / E_app - 1", "100 E .. 1000 E"]) < 2e-2);
    // the guard's estimate never exceeds the measured limit, at any penalty (0.69-0.76)
    for f in factors {
        let r = value(&rows, &[&format!("p = {f} E: estimate"), "guard is safe"]);
        assert!(r > 0.5 && r <= 1.0, "{f} E: estimate / limit {r}");
    }
}

#[test]
fn contact_penalty_map_closure_falls_as_one_over_p_force_is_the_weight_stiff_ones_refused() {
    let rows = verify_rows("penalty_map_contact");
    for f in [1.0, 10.0] {
        let e = value(&rows, &[&format!("p_c = {f} E: largest |interface force")]);
        assert!(e < 1e-4, "{f} E: force error {e}");
        let r = value(
            &rows,
            &[&format!("p_c = {f} E: refused"), "refused at the start"],
        );
        assert_eq!(r, 0.0);
        assert!(rows
            .iter()
            .any(|r| r["check"].as_str().unwrap().contains(&format!(
                "p_c = {f} E: refused at the start naming contact.penalty: no"
            ))));
    }
    let c1 = value(&rows, &["p_c = 1 E: mean closure"]);
    let c10 = value(&rows, &["p_c = 10 E: mean closure"]);
    let slope = (c10 / c1).log10();
    assert!(
        c1 > 0.0 && (slope + 1.0).abs() < 3e-2,
        "closure {c1} {c10}: slope {slope}"
    );
    // a stiffer contact penetrates less, though more slowly than 1 / p at a corner
    assert!(
        value(&rows, &["p_c = 10 E: max penetration"])
            < value(&rows, &["p_c = 1 E: max penetration"])
    );
    for f in [1000.0, 10000.0] {
        assert!(rows
            .iter()
            .any(|r| r["check"].as_str().unwrap().contains(&format!(
                "p_c = {f} E: refused at the start naming contact.penalty: yes"
            ))));
    }
}

#[test]
fn snap_back_map_newton_below_the_critical_length_cascade_and_fallback_above() {
    let rows = verify_rows("snap_back");
    let short = "L = 0.3 L_crit";
    let long = "L = 3 L_crit";
    // the measured brittleness C H max|dsigma/dw| is on the side the set-up intends
    for r in &rows {
        let c = r["check"].as_str().unwrap();
        let b: f64 = c
            .split("max|dsigma/dw| = ")
            .nth(1)
            .and_then(|s| s.split(')').next())
            .and_then(|s| s.parse().ok())
            .unwrap_or_else(|| panic!("no brittleness in {c}"));
        if c.starts_with(short) {
            assert!(b < 0.5, "{c}");
        } else {
            assert!(b > 2.0, "{c}");
        }
    }
    // below L_crit: every load step settles, no fallback, the work is the fracture energy's
    assert_eq!(
        value(&rows, &[short, "fallbacks to the relaxation + cascade"]),
        0.0
    );
    let w = value(&rows, &[short, "|work of the loads / joint dissipation"]);
    assert!(w < 2e-2, "{w}");
    // above: a cascade at a constant load; with few passes the fallback, counted
    assert!(
        value(
            &rows,
            &[long, "max_damage_passes = 60", "cascade rounds (theory"]
        ) >= 1.0
    );
    assert!(value(&rows, &[long, "max_damage_passes = 10", "Newton fallbacks"]) >= 1.0);
    for passes in ["60", "10"] {
        let tag = format!("max_damage_passes = {passes}");
        assert_eq!(value(&rows, &[long, &tag, "left unbroken"]), 0.0);
        assert_eq!(value(&rows, &[long, &tag, "missed the tolerance"]), 0.0);
        let l = value(&rows, &[long, &tag, "energy the series model releases"]);
        assert!(l < 0.1, "{tag}: {l}");
    }
    // the peak stress stays under the frozen secant's bound on both bars
    for bar in [short, long] {
        let over = value(
            &rows,
            &[bar, "max_damage_passes = 60", "peak stress / f_t - 1"],
        );
        assert!(over < 0.14, "{bar}: {over}");
    }
}

/// The brittle bar as written, with 10 damage passes per round: `fdemtm run` counts the
/// fallback in its summary, warns about it, and leaves no equilibrium unconverged.
#[test]
fn brittle_bar_run_counts_and_warns_about_the_fallback() {
    let d = tempdir();
    let case = std::fs::read_to_string(root().join("cases/verify/snap_back.toml"))
        .unwrap()
        .replace(
            "damage_tolerance = 1e-4\n",
            "damage_tolerance = 1e-4\nmax_damage_passes = 10\n",
        )
        .replace(
            "file = \"meshes/joint_block.msh\"",
            &format!(
                "file = \"{}\"",
                root().join("cases/verify/meshes/joint_block.msh").display()
            ),
        );
    let path = write(d.path(), "snap_back_run.toml", &case);
    let (o, s) = run_with_summary(1, &path, d.path());
    assert!(json_int(&s, "fallbacks") >= 1, "{s}");
    assert_eq!(json_int(&s, "unconverged"), 0, "{s}");
    assert!(json_int(&s, "broken_joints") >= 1, "{s}");
    assert!(
        text(&o).contains("fell back to the damped relaxation"),
        "{}",
        text(&o)
    );
}

//! Results do not depend on the rank count: the explicit scheme's fields are bitwise identical
//! on 1, 2 and 3 ranks, implicit ones agree to the solver tolerance, and the verification
//! cases pass on 2 and 3 ranks. The fields are read back from the HDF5 files with h5py and
//! meshio (scripts/check_output.py), real readers.

mod common;
use common::*;
use std::path::Path;
use std::process::Command;

/// Runs the strip case on `n` ranks into `dir/out_n`, returns the XDMF path and triangles.
fn run_on(n: usize, dir: &Path, scheme: &str, extra: &str) -> (std::path::PathBuf, usize) {
    let out = format!("out_{n}");
    let case = write(
        dir,
        &format!("case_{n}.toml"),
        &strip_case(scheme, extra, &out),
    );
    let o = mpirun(n, &["run", case.to_str().unwrap(), "--quiet"], dir);
    assert!(o.status.success(), "{}", text(&o));
    let s = String::from_utf8_lossy(&o.stdout);
    let tri: usize = s
        .split_whitespace()
        .zip(s.split_whitespace().skip(1))
        .find(|(_, w)| *w == "triangles,")
        .map(|(n, _)| n.parse().unwrap())
        .expect("triangle count in the summary");
    (dir.join(out).join("strip.xdmf"), tri)
}

#[test]
fn explicit_fields_are_bitwise_identical_on_1_2_3_ranks() {
    let d = tempdir();
    let (x1, n) = run_on(1, d.path(), "explicit", "");
    let (x2, _) = run_on(2, d.path(), "explicit", "");
    let (x3, _) = run_on(3, d.path(), "explicit", "");
    assert_same_fields(&x1, n, 5, &[&x2, &x3]);
}

/// Backward Euler through PETSc (CG + GAMG, whose aggregates and sums depend on the partition)
/// at a relative residual tolerance of 1e-12: measured 1.4e-12 (1 vs 2 ranks) and 1.8e-12
/// (1 vs 3) in temperature, 1.0e-10 at the default 1e-10; asserted below 1e-9. (The Jacobi CG
/// it replaced differed by 3e-16: not bitwise either, its dot products being MPI sums.)
#[test]
fn implicit_fields_agree_to_solver_tolerance_on_1_and_2_ranks() {
    let d = tempdir();
    let extra = "time_step = 5.0\ntolerance = 1e-12";
    let (x1, _) = run_on(1, d.path(), "backward_euler", extra);
    let (x2, _) = run_on(2, d.path(), "backward_euler", extra);
    let h1 = x1.with_extension("h5");
    let h2 = x2.with_extension("h5");
    let script = format!(
        "import h5py, numpy as np, sys\n\
         a = h5py.File('{}', 'r'); b = h5py.File('{}', 'r')\n\
         worst = 0.0\n\
         for k in a['steps']:\n\
         \x20   x = a['steps'][k]['temperature'][()]; y = b['steps'][k]['temperature'][()]\n\
         \x20   worst = max(worst, float(np.max(np.abs(x - y)) / np.max(np.abs(x))))\n\
         print(worst); sys.exit(0 if 0 < len(a['steps']) and worst < 1e-9 else 1)\n",
        h1.display(),
        h2.display()
    );
    let o = Command::new("python3")
        .arg("-c")
        .arg(script)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
}

fn verify_on(n: usize, only: Option<&str>) {
    let d = tempdir();
    let json = d.path().join("verify.json");
    let cases = root().join("cases/verify");
    let mut args = vec![
        "verify",
        "--cases",
        cases.to_str().unwrap(),
        "--json",
        json.to_str().unwrap(),
    ];
    if let Some(o) = only {
        args.extend(["--only", o]);
    }
    let o = mpirun(n, &args, d.path());
    assert!(o.status.success(), "{}", text(&o));
    let rows: Vec<serde_json::Value> =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert!(rows.len() >= 4, "{rows:?}");
    for r in &rows {
        for k in ["case", "check", "value", "tolerance", "pass", "wall_s"] {
            assert!(r.get(k).is_some(), "row lacks {k}: {r}");
        }
        assert_eq!(r["pass"], serde_json::Value::Bool(true), "{r}");
    }
    if only.is_none() && n == 1 {
        accepted_and_tables_current(&rows);
    }
}

/// Every check records its accepted value and has not drifted from it (5% of it plus 1% of
/// the tolerance; JSON writes an infinite value as null); the README's verification tables
/// are those `fdemtm verify --write-tables` makes from these rows.
fn accepted_and_tables_current(rows: &[serde_json::Value]) {
    let num = |v: &serde_json::Value| v.as_f64().unwrap_or(f64::INFINITY);
    let mut table_rows = Vec::new();
    for r in rows {
        let a = r.get("accepted").unwrap_or_else(|| {
            panic!("no accepted value: record it (scripts/accept-verification): {r}")
        });
        let (v, a, tol) = (num(&r["value"]), num(a), num(&r["tolerance"]));
        let same = (v.is_infinite() && v == a) || (v - a).abs() <= 0.05 * a.abs() + 0.01 * tol;
        assert!(
            same,
            "drifted from its accepted value {a:e}: {r} (accept it again once understood)"
        );
        let how = match r["at_least"].as_bool().unwrap() {
            true => fdemtm::verify::Check::AtLeast,
            false => fdemtm::verify::Check::AtMost,
        };
        table_rows.push(
            fdemtm::verify::Row::new(
                r["case"].as_str().unwrap(),
                r["check"].as_str().unwrap(),
                v,
                tol,
                how,
                0.0,
            )
            .with_accepted(Some(a)),
        );
    }
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let generated = fdemtm::verify::report::with_tables(&readme, &table_rows).unwrap();
    assert!(
        generated == readme,
        "the README's verification tables are stale: run `fdemtm verify --write-tables README.md`"
    );
}

/// The accepted values are those of 1 rank (Newton paths agree on other rank counts only to
/// their solver tolerance: the joint penalty map's deficit at 10^4 E is 1.73e-4 on 1 and 3
/// ranks, 1.34e-4 on 2).
#[test]
fn verification_values_are_the_accepted_ones_and_the_readme_tables_current_on_1_rank() {
    verify_on(1, None);
}

#[test]
fn verification_passes_on_2_ranks() {
    verify_on(2, None);
}

#[test]
fn verification_passes_on_3_ranks() {
    verify_on(3, None);
}

#[test]
fn cracking_fields_are_bitwise_identical_on_1_2_3_ranks() {
    let d = tempdir();
    let mut xdmf = Vec::new();
    let mut summaries = Vec::new();
    for n in 1..=3 {
        let out = format!("out_{n}");
        let case = write(d.path(), &format!("crack_{n}.toml"), &cracking_case(&out));
        let o = mpirun(n, &["run", case.to_str().unwrap(), "--quiet"], d.path());
        assert!(o.status.success(), "{}", text(&o));
        let s = String::from_utf8_lossy(&o.stdout).to_string();
        assert!(s.contains("broken joints"), "{s}");
        summaries.push(s);
        xdmf.push(d.path().join(out).join("crack.xdmf"));
    }
    // the runs break joints (the test would be weak otherwise)
    let broken: usize = summaries[0]
        .split("broken joints ")
        .nth(1)
        .and_then(|r| r.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .expect("broken joint count");
    assert!(broken > 0, "{}", summaries[0]);
    let n: usize = summaries[0]
        .split("case crack: ")
        .nth(1)
        .unwrap()
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert_same_fields(&xdmf[0], n, 3, &[&xdmf[1], &xdmf[2]]);
}

/// Newton equilibria (PETSc: Krylov + AMG, direct where it fails) are not bitwise rank-count
/// independent; they agree to the solver tolerance (measured on this plate at a residual
/// tolerance of 1e-6, 1 vs 2 and 3 ranks: 2e-11 to 2e-9 relative in displacement, stress and
/// damage; at the default 1e-4, up to 1.1e-4 in displacement).
#[test]
fn newton_fields_agree_to_solver_tolerance_on_1_2_3_ranks() {
    let d = tempdir();
    let mut h5 = Vec::new();
    for n in 1..=3 {
        let out = format!("out_{n}");
        let case = write(
            d.path(),
            &format!("newton_{n}.toml"),
            &damaging_case_newton(&out),
        );
        let (_, s) = run_with_summary(n, &case, d.path());
        assert!(s.contains("\"equilibrium\": \"newton\""), "{s}");
        assert_eq!(json_int(&s, "unconverged"), 0, "{s}");
        assert_eq!(json_int(&s, "fallbacks"), 0, "{s}");
        assert_eq!(json_int(&s, "ranks"), n as i64, "{s}");
        assert!(json_int(&s, "newton_iterations") > 0, "{s}");
        h5.push(d.path().join(out).join("crack.h5"));
    }
    for other in &h5[1..] {
        for field in ["displacement", "stress_xx", "damage"] {
            let r = relative_difference(&h5[0], other, field);
            // the equilibrium tolerance is 1e-6 of the largest force
            assert!(r < 1e-6, "{field}: relative difference {r:.3e}");
        }
    }
    // the joints did soften (the test would be weak otherwise)
    let script = format!(
        "import h5py\n\
         a = h5py.File('{}', 'r'); k = sorted(a['steps'], key=int)[-1]\n\
         print(a['steps'][k]['damage'][()].max())\n",
        h5[0].display()
    );
    let o = Command::new("python3")
        .args(["-c", &script])
        .output()
        .expect("python3");
    let dmax: f64 = String::from_utf8_lossy(&o.stdout)
        .trim()
        .parse()
        .expect("damage");
    assert!(dmax > 0.3 && dmax < 1.0, "largest damage {dmax}");
}

/// Newton's two linear paths (`mechanics.linear_solver`): every step by MUMPS, or GMRES + GAMG
/// (MUMPS only after a Krylov failure), reach the same equilibria to the solver tolerance
/// (measured on this plate: 3.4e-8 in displacement, 5e-9 in stress, 7.9e-8 in damage).
#[test]
fn newton_direct_and_krylov_linear_steps_agree() {
    let d = tempdir();
    let mut h5 = Vec::new();
    for solver in ["direct", "krylov"] {
        let out = format!("out_{solver}");
        let case = damaging_case_newton(&out).replace(
            "residual_tolerance = 1e-6\n",
            &format!("residual_tolerance = 1e-6\nlinear_solver = \"{solver}\"\n"),
        );
        let case = write(d.path(), &format!("{solver}.toml"), &case);
        let (_, s) = run_with_summary(1, &case, d.path());
        assert!(
            s.contains(&format!("\"linear_solver\": \"{solver}\"")),
            "{s}"
        );
        assert_eq!(json_int(&s, "unconverged"), 0, "{s}");
        assert_eq!(json_int(&s, "fallbacks"), 0, "{s}");
        let (newton, direct) = (
            json_int(&s, "newton_iterations"),
            json_int(&s, "direct_solves"),
        );
        assert!(newton > 0, "{s}");
        if solver == "direct" {
            assert_eq!(direct, newton, "{s}");
        } else {
            // the Krylov path did iterate (and solved most steps itself)
            assert!(json_int(&s, "linear_iterations") > 2 * newton, "{s}");
            assert!(direct < newton, "{s}");
        }
        h5.push(d.path().join(out).join("crack.h5"));
    }
    for field in ["displacement", "stress_xx", "damage"] {
        let r = relative_difference(&h5[0], &h5[1], field);
        eprintln!("{field}: direct vs krylov {r:.3e}");
        assert!(r < 1e-6, "{field}: relative difference {r:.3e}");
    }
}

/// `mechanics.reuse_tangent`: Newton steps with an earlier iterate's tangent (its
/// factorisation reused) reach the equilibria of the fresh-tangent path to the solver
/// tolerance on 1 and 2 ranks, with fewer assemblies than iterations. Without fracture (the
/// joints harden towards their strength, none softens): with damage the passes stop where
/// the growth falls below `damage_tolerance`, and which iterates they stop at depends on the
/// path (measured on this plate with fracture and `always`: 7.9e-3 in displacement against
/// the fresh path, the reason the default `intact` assembles afresh once a joint is damaged).
#[test]
fn newton_with_a_reused_tangent_reaches_the_same_equilibria() {
    let d = tempdir();
    let mut h5 = Vec::new();
    for (n, reuse) in [(1, "never"), (1, "always"), (2, "always"), (2, "intact")] {
        let out = format!("out_{n}_{reuse}");
        let case = damaging_case_newton(&out)
            .replace("fracture = true", "fracture = false")
            .replace(
                "residual_tolerance = 1e-6\n",
                &format!("residual_tolerance = 1e-6\nreuse_tangent = \"{reuse}\"\n"),
            );
        let case = write(d.path(), &format!("{out}.toml"), &case);
        let (_, s) = run_with_summary(n, &case, d.path());
        assert_eq!(json_int(&s, "fallbacks"), 0, "{s}");
        assert_eq!(json_int(&s, "unconverged"), 0, "{s}");
        let (its, assembled) = (
            json_int(&s, "newton_iterations"),
            json_int(&s, "tangent_assemblies"),
        );
        assert!(its > 0, "{s}");
        eprintln!("{n} rank(s), reuse {reuse}: {its} iterations, {assembled} assemblies");
        match reuse {
            "never" => assert_eq!(assembled, its, "{s}"),
            // measured: 1 assembly for 21 iterations (the fresh path: 14 of 14), on 1 and 2
            // ranks; fields 1.1e-8 (displacement) and 6e-9 (stress) from the fresh path's
            _ => assert!(2 * assembled <= its, "{s}"),
        }
        h5.push(d.path().join(out).join("crack.h5"));
    }
    for other in &h5[1..] {
        for field in ["displacement", "stress_xx"] {
            let r = relative_difference(&h5[0], other, field);
            eprintln!("{field}: fresh vs reused tangent {r:.3e}");
            assert!(r < 1e-5, "{field}: relative difference {r:.3e}");
        }
    }
}

/// A crack cascade that Newton's damage passes do not settle (forced here by one pass per
/// round, `mechanics.max_damage_passes = 1`: five rounds, then the fallback) is carried on by
/// the damped relaxation until no damage grows, handed back to Newton, and relaxed on to the
/// tolerance where Newton does not converge from there (on this plate it does not: the
/// relaxation's damaged joints unload along the full law, Newton's passes along the secant):
/// counted as a fallback, no unconverged equilibrium, on 1 and 2 ranks, which agree to the
/// relaxation's tolerance (its stop, tested every 10 steps, falls on another step where the
/// Newton states before it differ by the solver tolerance; measured 2.1e-5 in displacement,
/// 1.8e-5 in stress, 7.0e-5 in damage).
#[test]
fn an_unsettled_cascade_falls_back_to_the_relaxation_and_is_counted() {
    let d = tempdir();
    let mut h5 = Vec::new();
    for n in [1, 2] {
        let out = format!("out_{n}");
        let case = damaging_case_newton(&out)
            .replace(
                "residual_tolerance = 1e-6\n",
                "residual_tolerance = 1e-6\nmax_damage_passes = 1\n",
            )
            .replace(
                "max_relaxation_steps = 4000",
                "max_relaxation_steps = 200000",
            );
        let case = write(d.path(), &format!("{out}.toml"), &case);
        let (o, s) = run_with_summary(n, &case, d.path());
        assert_eq!(json_int(&s, "unconverged"), 0, "{s}");
        let fallbacks = json_int(&s, "fallbacks");
        assert!(fallbacks >= 1, "{s}");
        assert!(json_int(&s, "handbacks") <= fallbacks, "{s}");
        assert!(json_int(&s, "cascade_rounds") >= 4 * fallbacks, "{s}");
        // at least the quiet window before the handback
        assert!(json_int(&s, "explicit_steps") >= 2000, "{s}");
        assert!(
            text(&o).contains("fell back to the damped relaxation"),
            "{}",
            text(&o)
        );
        h5.push(d.path().join(out).join("crack.h5"));
    }
    for field in ["displacement", "stress_xx", "damage"] {
        let r = relative_difference(&h5[0], &h5[1], field);
        eprintln!("{field}: 1 vs 2 ranks {r:.3e}");
        assert!(r < 5e-4, "{field}: relative difference {r:.3e}");
    }
}

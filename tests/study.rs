//! `fdemtm study` (issue 12 items 2 and 3): the heat schemes' stability map against what the
//! theory predicts (explicit bounded up to its Gershgorin limit and diverging beyond twice it,
//! refused above it while the check is on; backward Euler bounded at any step; Crank-Nicolson
//! bounded up to twice the limit and ringing on a sharp jump at large steps), on 1 and 2 ranks;
//! a speed-accuracy sweep whose default point is the verification's own value, whose Pareto
//! front is undominated and whose steps and triangles are the runs'; the chart redrawn from
//! its table; bad study tables refused naming the key.

mod common;
use common::*;
use fdemtm::study::StudyTable;
use std::path::Path;

fn table(dir: &Path, case: &str) -> StudyTable {
    let text = std::fs::read_to_string(dir.join(format!("{case}_study.json"))).unwrap();
    serde_json::from_str(&text).unwrap()
}

/// `fdemtm study CASE --output-dir OUT EXTRA..` in `dir`, asserted to succeed.
fn study(dir: &Path, case: &Path, out: &Path, extra: &[&str]) {
    let mut args = vec![
        "study",
        case.to_str().unwrap(),
        "--output-dir",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let o = fdemtm(&args, dir);
    assert!(o.status.success(), "{}", text(&o));
}

/// `fdemtm run CASE --output-dir OUT --quiet --no-plots` in `dir`: its output and whether it
/// succeeded.
fn run_quiet(dir: &Path, case: &Path, out: &Path) -> (String, bool) {
    let o = fdemtm(
        &[
            "run",
            case.to_str().unwrap(),
            "--output-dir",
            out.to_str().unwrap(),
            "--quiet",
            "--no-plots",
        ],
        dir,
    );
    (text(&o), o.status.success())
}

fn factor(p: &fdemtm::study::StudyPoint) -> f64 {
    p.knobs["verify.params.step_factor"].as_f64().unwrap()
}

#[test]
fn heat_stability_map_meets_the_theory_on_one_and_two_ranks() {
    let dir = tempdir();
    let case = root().join("cases/verify/heat_stability.toml");
    let out = dir.path().join("one");
    study(dir.path(), &case, &out, &[]);
    let t = table(&out, "heat_stability");
    assert!(out.join("heat_stability_study.png").exists());
    assert_eq!(t.points.len(), 30);
    for p in &t.points {
        // every point's verdict row is the theory's (an open verdict passes by itself)
        assert!(p.pass && p.failure.is_none(), "{p:?}");
        let (f, e) = (factor(p), p.error.unwrap());
        match p.series.as_str() {
            s if s.starts_with("explicit") && f <= 1.0 => assert_eq!(e, 0.0, "{p:?}"),
            s if s.starts_with("explicit") && f > 2.0 => assert_eq!(e, f64::INFINITY, "{p:?}"),
            "backward Euler" => assert_eq!(e, 0.0, "{p:?}"),
            "Crank-Nicolson" if f <= 2.0 => assert_eq!(e, 0.0, "{p:?}"),
            "Crank-Nicolson" if f >= 100.0 => assert!(e >= 1e-3 && e.is_finite(), "{p:?}"),
            _ => {}
        }
        assert!(p.heat_steps > 0 || e.is_infinite(), "{p:?}");
    }
    // the theory's verdicts are named in the rows
    let bounded = t
        .points
        .iter()
        .filter(|p| p.checks[0].check.contains("theory: bounded"));
    assert_eq!(bounded.count(), 4 + 8 + 3);
    // no Pareto front on a stability map
    assert!(t.points.iter().all(|p| !p.pareto));
    // 2 ranks: the same verdicts, the implicit errors to the solver's tolerance
    let two = dir.path().join("two");
    let o = mpirun(
        2,
        &[
            "study",
            case.to_str().unwrap(),
            "--output-dir",
            two.to_str().unwrap(),
            "--only",
            "Crank",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", text(&o));
    let t2 = table(&two, "heat_stability");
    assert_eq!(t2.ranks, 2);
    let cn: Vec<_> = t
        .points
        .iter()
        .filter(|p| p.series == "Crank-Nicolson")
        .collect();
    assert_eq!(cn.len(), t2.points.len());
    for (a, b) in cn.iter().zip(&t2.points) {
        assert!(b.pass, "{b:?}");
        let (ea, eb) = (a.error.unwrap(), b.error.unwrap());
        assert!((ea - eb).abs() <= 1e-6, "{a:?} against {b:?}");
    }
}

#[test]
fn explicit_heat_above_its_limit_is_refused_while_checked() {
    let dir = tempdir();
    let case = std::fs::read_to_string(root().join("cases/verify/heat_stability.toml")).unwrap();
    let cases = dir.path().join("cases");
    std::fs::create_dir(&cases).unwrap();
    write(
        &cases,
        "refused.toml",
        &case.replace("step_factor = 1.0", "step_factor = 1.5"),
    );
    let o = fdemtm(&["verify", "--cases", cases.to_str().unwrap()], dir.path());
    let out = text(&o);
    assert!(o.status.success(), "{out}");
    assert!(
        out.contains("refused with the limit in its message (theory: refused)"),
        "{out}"
    );
    assert!(out.contains("1 passed, 0 failed"), "{out}");
}

/// The transient strip with a small sweep: the case as written is backward Euler, h = 5 mm,
/// 5 s steps.
fn sweep_case() -> String {
    let base = std::fs::read_to_string(root().join("cases/verify/transient_strip.toml")).unwrap();
    let base = &base[..base.find("[study]").unwrap()];
    let base = base
        .replace("element_size = 0.0025", "element_size = 0.005")
        .replace("time_step = 2.0", "time_step = 5.0");
    format!(
        r#"{base}
[study]
title = "small sweep"
error = "relative L2 error"
remove = ["thermal.adaptive", "verify.run", "verify.order"]

[[study.series]]
label = "explicit"
remove = ["thermal.time_step"]
set = {{ "thermal.scheme" = "explicit" }}
knobs = {{ "mesh.element_size" = [0.01, 0.005] }}

[[study.series]]
label = "backward Euler"
set = {{ "thermal.scheme" = "backward_euler" }}
knobs = {{ "mesh.element_size" = [0.01, 0.005], "thermal.time_step" = [20.0, 5.0] }}
"#
    )
}

#[test]
fn speed_accuracy_sweep_table_front_and_replot() {
    let dir = tempdir();
    let case = write(dir.path(), "sweep.toml", &sweep_case());
    let out = dir.path().join("out");
    study(dir.path(), &case, &out, &["--repeat", "2"]);
    let t = table(&out, "transient_strip");
    assert_eq!(t.points.len(), 6);
    assert_eq!(t.tolerance, Some(1e-2));
    // the default point is the case as written (after the study's removals): its error is what
    // `fdemtm verify` reports for that case
    let defaults: Vec<_> = t.points.iter().filter(|p| p.default).collect();
    assert_eq!(defaults.len(), 1);
    let d = defaults[0];
    assert_eq!(d.series, "backward Euler");
    // the case as written, with the study's removals
    let mut doc: toml::Table = toml::from_str(&sweep_case()).unwrap();
    for k in ["thermal.adaptive", "verify.run", "verify.order", "study"] {
        fdemtm::study::keys::remove(&mut doc, k).unwrap();
    }
    fdemtm::study::without_accepted(&mut doc);
    let plain = write(dir.path(), "plain.toml", &toml::to_string(&doc).unwrap());
    let cases = dir.path().join("plain");
    std::fs::create_dir(&cases).unwrap();
    std::fs::rename(&plain, cases.join("plain.toml")).unwrap();
    let json = dir.path().join("rows.json");
    let o = fdemtm(
        &[
            "verify",
            "--cases",
            cases.to_str().unwrap(),
            "--json",
            json.to_str().unwrap(),
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", text(&o));
    let rows: Vec<serde_json::Value> =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let largest = rows
        .iter()
        .filter(|r| r["check"].as_str().unwrap().contains("relative L2 error"))
        .map(|r| r["value"].as_f64().unwrap())
        .fold(0.0, f64::max);
    assert_eq!(d.error, Some(largest));
    // steps and triangles are the runs': fixed steps over 3000 s
    for p in t.points.iter().filter(|p| p.series == "backward Euler") {
        let dt = p.knobs["thermal.time_step"].as_f64().unwrap();
        assert_eq!(p.heat_steps, (3000.0 / dt).round() as u64, "{p:?}");
        assert!(p.triangles > 0 && p.wall_s > 0.0);
    }
    let fine = |s: &str, h: f64| {
        t.points
            .iter()
            .find(|p| p.series == s && p.knobs["mesh.element_size"].as_f64() == Some(h))
            .unwrap()
    };
    assert!(fine("explicit", 0.005).error < fine("explicit", 0.01).error);
    assert!(fine("explicit", 0.005).triangles > fine("explicit", 0.01).triangles);
    // the front: not empty, and no point dominates a point on it
    let front: Vec<_> = t.points.iter().filter(|p| p.pareto).collect();
    assert!(!front.is_empty());
    for f in &front {
        assert!(f.pass, "{f:?}");
        assert!(
            !t.points
                .iter()
                .any(|q| q.pass && q.wall_s < f.wall_s && q.error < f.error),
            "{f:?}"
        );
    }
    // the chart, and again from the table alone
    let png = out.join("transient_strip_study.png");
    std::fs::remove_file(&png).unwrap();
    let o = fdemtm(
        &[
            "study",
            "--replot",
            out.join("transient_strip_study.json").to_str().unwrap(),
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(&std::fs::read(&png).unwrap()[1..4], b"PNG");
}

#[test]
fn bad_study_tables_are_refused_naming_the_key() {
    let dir = tempdir();
    let out = dir.path().join("out");
    let run = |name: &str, text: &str| {
        let case = write(dir.path(), name, text);
        fdemtm(
            &[
                "study",
                case.to_str().unwrap(),
                "--output-dir",
                out.to_str().unwrap(),
            ],
            dir.path(),
        )
    };
    let base = sweep_case();
    let base = &base[..base.find("[study]").unwrap()];
    for (case_text, expect) in [
        (base.to_string(), "no [study] table".to_string()),
        (
            format!("{base}[study]\nerror = \"x\"\n[[study.series]]\nlabel = \"a\"\nknobs = {{ \"thermal.time_stepp\" = [1.0] }}\n"),
            "time_stepp".to_string(),
        ),
        (
            format!("{base}[study]\nerror = \"x\"\nremove = [\"thermal.nothing\"]\n[[study.series]]\nlabel = \"a\"\n"),
            "study.remove: 'thermal.nothing' is not in the case".to_string(),
        ),
        (
            format!("{base}[study]\nerror = \"x\"\nx = \"mesh.element_size\"\n[[study.series]]\nlabel = \"a\"\n"),
            "study.x: 'mesh.element_size' is not a knob of the series 'a'".to_string(),
        ),
    ] {
        let o = run("bad.toml", &case_text);
        let all = text(&o);
        assert!(!o.status.success(), "{all}");
        assert!(all.contains(&expect), "expected '{expect}' in {all}");
        assert!(!all.contains("panicked"), "{all}");
        assert!(files_in(&out).is_empty(), "{all}");
    }
}

#[test]
fn accuracy_targets_say_what_they_chose_and_refuse_bad_ones() {
    let dir = tempdir();
    let case = root().join("cases/verify/transient_strip_accuracy.toml");
    let out = dir.path().join("out");
    let (all, ok) = run_quiet(dir.path(), &case, &out);
    assert!(ok, "{all}");
    assert!(
        all.contains("accuracy: temperature error <= 3e-4: thermal.scheme = "),
        "{all}"
    );
    assert!(
        all.contains("scaled by the heat's penetration depth"),
        "{all}"
    );
    // a hand-set scheme stays, the rest is chosen for it
    let text_in = std::fs::read_to_string(&case).unwrap();
    let hand = text_in.replace("[thermal]\n", "[thermal]\nscheme = \"backward_euler\"\n");
    let p = write(dir.path(), "hand.toml", &hand);
    let (all, ok) = run_quiet(dir.path(), &p, &out);
    assert!(ok, "{all}");
    assert!(
        all.contains("thermal.scheme = \"backward_euler\" (as the case sets it)")
            && all.contains("front that meets it: backward Euler"),
        "{all}"
    );
    // a target that no backward Euler point of the front reaches: refused with the reason
    let p = write(
        dir.path(),
        "hand.toml",
        &hand.replace("temperature = 3e-4", "temperature = 1e-4"),
    );
    let empty = dir.path().join("refused");
    let (all, ok) = run_quiet(dir.path(), &p, &empty);
    assert!(!ok, "{all}");
    assert!(
        all.contains("accuracy.temperature: no setting of the transient-heat front reaches a temperature error of 1e-4 with thermal.scheme = \"backward_euler\""),
        "{all}"
    );
    assert!(files_in(&empty).is_empty(), "{all}");
    for (bad, expect) in [
        ("temperature = 3e-4", "temperature = -1.0"),
        ("temperature = 3e-4", "speed = 1.0"),
    ] {
        let p = write(dir.path(), "bad.toml", &text_in.replace(bad, expect));
        let empty = dir.path().join("empty");
        let (all, ok) = run_quiet(dir.path(), &p, &empty);
        assert!(!ok, "{all}");
        assert!(all.contains("accuracy."), "{all}");
        assert!(!all.contains("panicked"), "{all}");
        assert!(files_in(&empty).is_empty(), "{all}");
    }
}

#[test]
fn central_difference_map_meets_the_damped_limit() {
    let dir = tempdir();
    let case = root().join("cases/verify/stability_central_difference.toml");
    let out = dir.path().join("out");
    study(dir.path(), &case, &out, &[]);
    let t = table(&out, "stability_central_difference");
    assert_eq!(t.points.len(), 22);
    let f = |p: &fdemtm::study::StudyPoint| p.knobs["verify.params.map_factor"].as_f64().unwrap();
    for p in &t.points {
        // every point's verdict is the theory's: sqrt(1 + zeta^2) - zeta of 2 / omega_max
        assert!(p.pass && p.failure.is_none(), "{p:?}");
        let limit = match p.series.as_str() {
            "undamped" => 1.0,
            s if s.starts_with("damping ratio 0.25") => (1.0f64 + 0.0625).sqrt() - 0.25,
            _ => 2f64.sqrt() - 1.0,
        };
        let e = p.error.unwrap();
        if f(p) < 0.98 * limit {
            assert!(e <= 1.05, "{p:?}");
        } else if f(p) > 1.02 * limit {
            assert!(e >= 10.0, "{p:?}");
        }
        assert!(
            p.checks[0].check.contains("theory: bounded") == (f(p) < 0.98 * limit),
            "{p:?}"
        );
    }
}

#[test]
fn relaxation_steps_against_damping_are_u_shaped() {
    let dir = tempdir();
    let case = root().join("cases/verify/relaxation_damping.toml");
    let out = dir.path().join("out");
    study(dir.path(), &case, &out, &[]);
    let t = table(&out, "relaxation_damping");
    let steps = |d: f64| {
        let p = t
            .points
            .iter()
            .find(|p| p.knobs["mechanics.damping"].as_f64() == Some(d))
            .unwrap();
        assert!(p.pass, "{p:?}");
        p.explicit_steps as f64
    };
    let min = t.points.iter().map(|p| p.explicit_steps).min().unwrap() as f64;
    // the fewest steps near the slowest mode's critical damping (0.029 of mu_c here)
    assert!(steps(0.01) == min || steps(0.03) == min, "{t:?}");
    // too little: the slowest mode rings down at the damping's rate (steps ~ 1 / damping)
    let under = steps(0.001) / steps(0.003);
    assert!((2.0..=4.5).contains(&under), "{under}");
    // too much: it creeps at omega_1^2 / damping (steps ~ damping)
    let over = steps(1.0) / steps(0.3);
    assert!((2.5..=4.5).contains(&over), "{over}");
    assert!(steps(0.001) > 5.0 * min && steps(1.0) > 10.0 * min);
}

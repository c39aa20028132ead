//! Error-controlled heat steps (`[thermal.adaptive]`) in a coupled cracking run: the summary
//! lists every step, a burst of breakage shortens the next step, the steps do not depend on the
//! rank count (beyond the solver tolerance), and a stopped run restarts onto the steps of the
//! uninterrupted one.

mod common;

use common::*;

/// The heated plate of `cracking_case` with backward-Euler heat under adaptive steps (2 K per
/// step, from 0.05 s; a burst is 2 breakages), Newton equilibria, checkpoints every second.
fn adaptive_case(out: &str) -> String {
    cracking_case(out)
        .replace("scheme = \"explicit\"", "scheme = \"backward_euler\"")
        .replace(
            "[[thermal.boundary]]",
            "[thermal.adaptive]\ntolerance = 2.0\ninitial_step = 0.05\nburst = 2\n\
             [[thermal.boundary]]",
        )
        .replace(
            "equilibrium = \"relaxation\"\nmax_relaxation_steps = 4000\n",
            "residual_tolerance = 1e-6\n",
        )
        .replace("end = 1.0", "end = 4.0")
        .replace(
            "interval = 0.5",
            "interval = 1.0\ncheckpoint_interval = 1.0",
        )
}

/// The summary's heat-step log: (accepted steps as [end time, step], rejected, burst cuts).
fn step_log(summary: &str) -> (Vec<[f64; 2]>, u64, u64) {
    let v: serde_json::Value = serde_json::from_str(summary).expect("summary JSON");
    let h = &v["heat_step_control"];
    let steps = h["steps"]
        .as_array()
        .expect("heat_step_control.steps")
        .iter()
        .map(|s| [s[0].as_f64().unwrap(), s[1].as_f64().unwrap()])
        .collect();
    (
        steps,
        h["rejected"].as_u64().unwrap(),
        h["burst_cuts"].as_u64().unwrap(),
    )
}

fn assert_same_steps(a: &[[f64; 2]], b: &[[f64; 2]], what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: {a:?}\n{b:?}");
    for (x, y) in a.iter().zip(b) {
        for k in 0..2 {
            assert!(
                (x[k] - y[k]).abs() <= 1e-6 * x[k].abs().max(1e-3),
                "{what}: {x:?} against {y:?}"
            );
        }
    }
}

#[test]
fn adaptive_steps_are_listed_shortened_by_bursts_and_rank_count_independent() {
    let d = tempdir();
    let c1 = write(d.path(), "one.toml", &adaptive_case("one"));
    let c2 = write(d.path(), "two.toml", &adaptive_case("two"));
    let (o1, s1) = run_with_summary(1, &c1, d.path());
    let (_, s2) = run_with_summary(2, &c2, d.path());
    let (steps, _, bursts) = step_log(&s1);
    // the steps sum to the end time, grow from the initial step, and every one is listed
    let total: f64 = steps.iter().map(|s| s[1]).sum();
    assert!((total - 4.0).abs() < 1e-9, "steps sum to {total}");
    assert_eq!(steps.len() as i64, json_int(&s1, "heat_steps"));
    assert_eq!(steps[0][1], 0.05);
    let largest = steps.iter().map(|s| s[1]).fold(0.0, f64::max);
    assert!(largest > 0.3, "the step never grew: {steps:?}");
    // the plate cracks in bursts: a burst shortened the next step
    assert!(json_int(&s1, "crack_events") >= 2, "{s1}");
    assert!(bursts >= 1, "no burst cut: {s1}");
    let out = String::from_utf8_lossy(&o1.stdout);
    assert!(out.contains("heat steps: adaptive"), "{out}");
    // the fracture bookkeeping (thermal nodes split after breakage) is timed apart, every
    // step of it listed, every crack event's joint split once
    for s in [&s1, &s2] {
        let v: serde_json::Value = serde_json::from_str(s).unwrap();
        let rebuilds = v["thermal_rebuilds"].as_u64().unwrap();
        assert!(rebuilds >= 1, "{s}");
        assert!(
            v["phases_s"]["fracture_bookkeeping"].as_f64().unwrap() > 0.0,
            "{s}"
        );
        let b = &v["fracture_bookkeeping"];
        assert_eq!(b["steps"].as_u64(), Some(rebuilds), "{s}");
        assert_eq!(
            b["per_step"].as_array().map(|a| a.len() as u64),
            Some(rebuilds)
        );
        assert_eq!(
            b["joints"].as_i64(),
            Some(json_int(s, "crack_events")),
            "{s}"
        );
        let per_step: u64 = b["per_step"]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| r["joints"].as_f64().unwrap() as u64)
            .sum();
        assert_eq!(Some(per_step), b["joints"].as_u64());
        assert!(b["thermal_lists_s"].as_f64().unwrap() > 0.0, "{s}");
    }
    // two ranks take the same steps (implicit: to the solver tolerance) and break the same
    let (steps2, _, _) = step_log(&s2);
    assert_same_steps(&steps, &steps2, "1 against 2 ranks");
    assert_eq!(json_int(&s1, "crack_events"), json_int(&s2, "crack_events"));
}

#[test]
fn a_stopped_adaptive_run_restarts_onto_the_uninterrupted_steps() {
    let d = tempdir();
    let reference = write(d.path(), "ref.toml", &adaptive_case("ref"));
    let (_, s_ref) = run_with_summary(1, &reference, d.path());
    let cut = write(d.path(), "cut.toml", &adaptive_case("cut"));
    let out = stop_after_checkpoint(
        &["run", cut.to_str().unwrap(), "--quiet"],
        d.path(),
        &d.path().join("cut/crack.checkpoint.h5"),
    );
    assert_eq!(
        out.status.code(),
        Some(75),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json = d.path().join("cut.summary.json");
    let o = fdemtm(
        &[
            "run",
            "cut.toml",
            "--quiet",
            "--restart",
            "cut/crack.checkpoint.h5",
            "--summary-json",
            json.to_str().unwrap(),
        ],
        d.path(),
    );
    assert!(o.status.success(), "{}", text(&o));
    let s_cut = std::fs::read_to_string(&json).unwrap();
    assert_eq!(json_int(&s_cut, "restarts"), 1, "{s_cut}");
    let (a, ra, ba) = step_log(&s_ref);
    let (b, rb, bb) = step_log(&s_cut);
    assert_same_steps(&a, &b, "uninterrupted against restarted");
    assert_eq!((ra, ba), (rb, bb));
    assert_eq!(
        json_int(&s_ref, "crack_events"),
        json_int(&s_cut, "crack_events")
    );
}

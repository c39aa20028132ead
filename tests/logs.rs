//! What a run prints for its user: progress lines in batch logs (stderr not a terminal), the
//! progress bar from the first step on a terminal, nothing of either with `--quiet`, and the
//! error of a failed multi-rank run printed once.

mod common;
use common::*;
use std::process::Command;

fn progress_lines(stderr: &[u8]) -> Vec<String> {
    String::from_utf8_lossy(stderr)
        .lines()
        .filter(|l| l.starts_with("progress: "))
        .map(str::to_string)
        .collect()
}

/// A heat run of 20 steps off a terminal: a line at every tenth of the end time (10), the
/// last at 100 %; `--quiet` prints none.
#[test]
fn batch_logs_get_a_progress_line_every_tenth() {
    let d = tempdir();
    let case = write(
        d.path(),
        "case.toml",
        &strip_case("crank_nicolson", "time_step = 10.0", "out"),
    );
    let o = fdemtm(&["run", case.to_str().unwrap()], d.path());
    assert!(o.status.success(), "{}", text(&o));
    let lines = progress_lines(&o.stderr);
    assert_eq!(lines.len(), 10, "{}", text(&o));
    assert!(lines[9].starts_with("progress: 100% t = 2.000e2 s of 2.000e2 s, step 20,"));
    assert!(lines
        .iter()
        .all(|l| l.ends_with(" s elapsed") && !l.contains("crack")));
    let o = fdemtm(&["run", case.to_str().unwrap(), "--quiet"], d.path());
    assert!(o.status.success(), "{}", text(&o));
    assert!(progress_lines(&o.stderr).is_empty(), "{}", text(&o));
}

/// With mechanics on 2 ranks: one set of lines (rank 0's), with the crack events summed over
/// the ranks (the last line has the run's total).
#[test]
fn progress_lines_count_crack_events_over_ranks() {
    let d = tempdir();
    let case = write(d.path(), "case.toml", &cracking_case("out"));
    let o = mpirun(2, &["run", case.to_str().unwrap()], d.path());
    assert!(o.status.success(), "{}", text(&o));
    let lines = progress_lines(&o.stderr);
    assert!(!lines.is_empty() && lines.len() <= 10, "{}", text(&o));
    let last = lines.last().unwrap();
    assert!(last.starts_with("progress: 100% "), "{last}");
    let total = crack_events_of(&String::from_utf8_lossy(&o.stdout));
    assert!(total > 0, "{}", text(&o));
    assert!(last.contains(&format!(", {total} crack event")), "{last}");
}

/// On a terminal (a pseudo-terminal by `script`) the bar shows for a run of 20 steps.
#[test]
fn terminal_shows_the_bar_for_short_runs() {
    if Command::new("script").arg("--version").output().is_err() {
        println!("skipped: no `script` (util-linux) to run under a pseudo-terminal");
        return;
    }
    let d = tempdir();
    let case = write(
        d.path(),
        "case.toml",
        &strip_case("crank_nicolson", "time_step = 10.0", "out"),
    );
    let cmd = format!("{BIN} run {} --threads 1", case.display());
    let o = Command::new("script")
        .args(["-qec", &cmd, "/dev/null"])
        .env("TERM", "xterm")
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .current_dir(d.path())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let all = String::from_utf8_lossy(&o.stdout);
    assert!(all.contains("/20 steps"), "{all}");
    assert!(!all.contains("progress: "), "{all}");
}

/// A bad case, and a run that fails mid-way (CG allowed one iteration), on 2 and 3 ranks:
/// every rank fails with the same message, printed once (it was printed by every rank).
#[test]
fn errors_of_all_ranks_are_printed_once() {
    let d = tempdir();
    let t = strip_case("explicit", "", "out").replace("density", "densty");
    let bad = write(d.path(), "bad.toml", &t);
    let t = strip_case(
        "crank_nicolson",
        "time_step = 10.0\nmax_iterations = 1\ntolerance = 1e-14",
        "out",
    );
    let mid = write(d.path(), "mid.toml", &t);
    for (case, needle, n) in [
        (&bad, "densty", 2),
        (&bad, "densty", 3),
        (&mid, "CG did not converge", 2),
        (&mid, "CG did not converge", 3),
    ] {
        let o = mpirun(n, &["run", case.to_str().unwrap(), "--quiet"], d.path());
        assert!(!o.status.success(), "{}", text(&o));
        let err = String::from_utf8_lossy(&o.stderr);
        let errors: Vec<&str> = err.lines().filter(|l| l.contains("error")).collect();
        assert_eq!(errors.len(), 1, "{n} ranks:\n{}", text(&o));
        assert!(
            errors[0].starts_with("error: ") && errors[0].contains(needle),
            "{}",
            errors[0]
        );
    }
}

//! Contact between fragments and bodies (`physics.contact`): fields do not depend on the rank
//! count (pairs that straddle ranks included), heat crosses closed cracks, bad `[contact]`
//! input is refused before any output, fragments flying out of the scene stop the run with
//! the output kept, and bodies that never meet move exactly as without contact.
//! The fields are read back with h5py and meshio (scripts/check_output.py).

mod common;
use common::*;
use std::path::{Path, PathBuf};
use std::process::Output;
use std::sync::Mutex;

/// One MPI run of this file at a time: oversubscribed ranks of concurrent runs spinning on
/// the same cores slow every run down several times.
static MPI: Mutex<()> = Mutex::new(());

fn mpirun_one(n: usize, args: &[&str], cwd: &Path) -> Output {
    let _one = MPI.lock().unwrap_or_else(|e| e.into_inner());
    mpirun(n, args, cwd)
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).to_string()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).to_string()
}

/// A verification case of cases/verify as text: its `[verify]` tables dropped, its mesh path
/// made absolute (the case is written elsewhere).
fn verify_case(name: &str) -> String {
    let t = std::fs::read_to_string(root().join("cases/verify").join(name)).unwrap();
    let t = match t.find("\n[verify]") {
        Some(i) => t[..i + 1].to_string(),
        None => t,
    };
    let meshes = root().join("cases/verify/meshes");
    let r = t.replace(
        "file = \"meshes/",
        &format!("file = \"{}/", meshes.display()),
    );
    assert_ne!(r, t, "{name}: no mesh file to rewrite");
    r
}

/// `text` with `from` replaced by `to`, which must occur exactly once.
fn edit(text: &str, from: &str, to: &str) -> String {
    assert_eq!(
        text.matches(from).count(),
        1,
        "{from:?} not once in\n{text}"
    );
    text.replace(from, to)
}

/// The number printed just before `label` in the summary line starting `line`.
fn count_before(summary: &str, line: &str, label: &str) -> f64 {
    let l = summary
        .lines()
        .find(|l| l.starts_with(line))
        .unwrap_or_else(|| panic!("no line {line:?} in\n{summary}"));
    let head = l
        .split(label)
        .next()
        .filter(|h| h.len() < l.len())
        .unwrap_or_else(|| panic!("no {label:?} in {l:?}"));
    head.split_whitespace()
        .last()
        .and_then(|w| w.parse().ok())
        .unwrap_or_else(|| panic!("no number before {label:?} in {l:?}"))
}

/// The number printed just after `label` in the summary.
fn value_after(summary: &str, label: &str) -> f64 {
    summary
        .split(label)
        .nth(1)
        .and_then(|r| r.split_whitespace().next())
        .map(|w| w.trim_end_matches([',', ';']))
        .and_then(|w| w.parse().ok())
        .unwrap_or_else(|| panic!("no number after {label:?} in\n{summary}"))
}

fn contact_stat(summary: &str, label: &str) -> f64 {
    count_before(summary, "contact:", label)
}

/// Runs `case_text` on `n` ranks in `dir` (as `name_n.toml`), expects success, returns stdout.
fn run_ok(n: usize, dir: &Path, name: &str, case_text: &str) -> String {
    let case = write(dir, &format!("{name}_{n}.toml"), case_text);
    let o = mpirun_one(n, &["run", case.to_str().unwrap(), "--quiet"], dir);
    assert!(o.status.success(), "{}", text(&o));
    stdout(&o)
}

#[test]
fn contact_fields_are_bitwise_identical_on_1_2_3_ranks() {
    let d = tempdir();
    let base = verify_case("contact_brazilian.toml");
    let base = edit(
        &base,
        "fields = false",
        "fields = true\ndirectory = \"OUT\"",
    );
    let base = edit(&base, "interval = 5.0e-6", "interval = 2.5e-4");
    let base = edit(&base, "end = 2.0e-3", "end = 1.5e-3");
    let mut xdmf: Vec<PathBuf> = Vec::new();
    let mut summaries = Vec::new();
    for n in 1..=3 {
        let out = format!("out_{n}");
        let s = run_ok(n, d.path(), "disk", &base.replace("OUT", &out));
        xdmf.push(d.path().join(out).join("contact_brazilian.xdmf"));
        summaries.push(s);
    }
    for s in &summaries {
        // the disk splits: cracks open and close, so contact has work to do
        assert!(value_after(s, "broken joints ") > 0.0, "{s}");
        assert!(contact_stat(s, "touching") > 0.0, "{s}");
    }
    assert_eq!(contact_stat(&summaries[0], "contact ghosts"), 0.0);
    // pairs straddle the ranks, and the pairs found are the same
    assert!(
        contact_stat(&summaries[2], "contact ghosts") > 0.0,
        "{}",
        summaries[2]
    );
    for s in &summaries[1..] {
        for label in ["candidate pairs", "touching", "triangles in contact search"] {
            assert_eq!(
                contact_stat(s, label),
                contact_stat(&summaries[0], label),
                "{label}:\n{}\n{s}",
                summaries[0]
            );
        }
        assert_eq!(
            value_after(s, "broken joints "),
            value_after(&summaries[0], "broken joints ")
        );
    }
    let n = value_after(&summaries[0], "case contact_brazilian: ") as usize;
    assert_eq!(n, 448);
    // 0, 0.25, ..., 1.5 ms
    assert_same_fields(&xdmf[0], n, 7, &[&xdmf[1], &xdmf[2]]);
}

/// The heated, fracturing plate with contact on and `[contact]` lines `table`.
fn cracking_contact(out: &str, table: &str) -> String {
    let t = cracking_case(out);
    let t = edit(&t, "fracture = true\n", "fracture = true\ncontact = true\n");
    edit(&t, "[time]\n", &format!("[contact]\n{table}\n[time]\n"))
}

#[test]
fn thermal_fracture_contact_fields_are_identical_on_1_and_2_ranks() {
    let d = tempdir();
    let mut xdmf = Vec::new();
    let mut summaries = Vec::new();
    for n in 1..=2 {
        let out = format!("out_{n}");
        let t = cracking_contact(&out, "conductance = 1000.0");
        summaries.push(run_ok(n, d.path(), "crack", &t));
        xdmf.push(d.path().join(out).join("crack.xdmf"));
    }
    let s = &summaries[0];
    assert!(value_after(s, "broken joints ") > 0.0, "{s}");
    assert!(contact_stat(s, "touching") > 0.0, "{s}");
    assert!(
        contact_stat(&summaries[1], "contact ghosts") > 0.0,
        "{}",
        summaries[1]
    );
    assert_eq!(
        contact_stat(s, "candidate pairs"),
        contact_stat(&summaries[1], "candidate pairs")
    );
    let n = value_after(s, "case crack: ") as usize;
    assert_same_fields(&xdmf[0], n, 3, &[&xdmf[1]]);
    // the conductance of the closed crack faces is used: without it (and without the gap
    // conductance) the temperatures differ
    let t = cracking_contact("out_0", "conductance = 0.0");
    let t = edit(
        &t,
        "initial_temperature = 293.15\n",
        "initial_temperature = 293.15\ngap_conductance = 0.0\n",
    );
    run_ok(1, d.path(), "insulated", &t);
    let script = format!(
        "import h5py, numpy as np, sys\n\
         a = h5py.File('{}', 'r'); b = h5py.File('{}', 'r')\n\
         k = sorted(a['steps'], key=int)[-1]\n\
         dt = np.max(np.abs(a['steps'][k]['temperature'][()] - b['steps'][k]['temperature'][()]))\n\
         print(k, dt); sys.exit(0 if dt > 1.0 else 1)\n",
        xdmf[0].with_extension("h5").display(),
        d.path().join("out_0/crack.h5").display()
    );
    let o = python(&script);
    assert!(o.status.success(), "{}", text(&o));
}

/// Runs `fdemtm run CASE` and checks: failure, every `needle` in stderr, nothing in `out/`.
fn expect_failure(case_text: &str, needles: &[&str]) {
    let d = tempdir();
    let case = write(d.path(), "case.toml", case_text);
    let o = fdemtm(&["run", case.to_str().unwrap(), "--quiet"], d.path());
    assert!(!o.status.success(), "expected failure\n{}", text(&o));
    let err = stderr(&o);
    for n in needles {
        assert!(err.contains(n), "stderr lacks {n:?}\n{}", text(&o));
    }
    assert!(!err.contains("panicked"), "panic\n{}", text(&o));
    let left = files_in(&d.path().join("out"));
    assert!(left.is_empty(), "files left behind: {left:?}");
}

/// The collision case writing fields into `out`.
fn collision(out: &str) -> String {
    let t = verify_case("contact_collision.toml");
    edit(
        &t,
        "fields = false",
        &format!("fields = true\ndirectory = \"{out}\""),
    )
}

#[test]
fn bad_contact_input_is_refused_before_any_output() {
    // a [contact] table while contact is off (absent and explicitly false)
    let t = edit(
        &cracking_case("out"),
        "[time]\n",
        "[contact]\npenalty = 1e11\n[time]\n",
    );
    expect_failure(&t, &["case.toml:37", "`contact`", "physics.contact is off"]);
    let t = edit(
        &cracking_contact("out", ""),
        "contact = true",
        "contact = false",
    );
    // at the [contact] table (the TOML spans), not at the first text `contact =`
    expect_failure(
        &t,
        &["case.toml:38:1", "`contact`", "physics.contact is off"],
    );
    // contact without mechanics
    let t = edit(
        &strip_case("explicit", "", "out"),
        "name = \"strip\"\n",
        "name = \"strip\"\n[physics]\nthermal = true\ncontact = true\n",
    );
    expect_failure(
        &t,
        &["case.toml:4", "`contact`", "contact needs mechanics = true"],
    );
    // an unknown key
    let t = cracking_contact("out", "penalty = 5e11\nstiffness = 3.0");
    expect_failure(
        &t,
        &["case.toml:40", "unknown field `stiffness`", "max_extent"],
    );
    // the buffer, and the other numbers
    for (line, needles) in [
        (
            "buffer = 0.0",
            vec!["`buffer`", "must lie in (0, 2]", "got 0"],
        ),
        (
            "buffer = 2.5",
            vec!["`buffer`", "must lie in (0, 2]", "got 2.5"],
        ),
        ("penalty = -1e11", vec!["`penalty`", "must be positive"]),
        ("friction = -0.1", vec!["`friction`"]),
        ("max_extent = 0.5", vec!["`max_extent`", ">= 1"]),
        ("conductance = -1.0", vec!["`conductance`"]),
        (
            "equilibrium_friction = \"slip\"",
            vec![
                "`equilibrium_friction`",
                "\"stick\" or \"held\"",
                "got \"slip\"",
            ],
        ),
    ] {
        let t = cracking_contact("out", line);
        let mut n = vec!["case.toml:39"];
        n.extend(needles);
        expect_failure(&t, &n);
    }
    // a conductance where no heat crosses cracks: no thermal physics, or no fracture
    let t = edit(
        &collision("out"),
        "friction = 0.0\n",
        "friction = 0.0\nconductance = 1000.0\n",
    );
    expect_failure(
        &t,
        &["case.toml:", "`conductance`", "needs thermal and fracture"],
    );
    let t = edit(
        &cracking_contact("out", "conductance = 1000.0"),
        "fracture = true",
        "fracture = false",
    );
    expect_failure(
        &t,
        &[
            "case.toml:39",
            "`conductance`",
            "needs thermal and fracture",
        ],
    );
    // a penalty that makes the stable step tiny
    let t = edit(
        &collision("out"),
        "[contact]\npenalty = 5e11\n",
        "[contact]\npenalty = 1e17\n",
    );
    expect_failure(
        &t,
        &[
            "case.toml",
            "contact penalty 1.000e17 Pa",
            "makes the stable mechanical step",
            "times below",
            "lower contact.penalty",
        ],
    );
}

/// The collision blocks moving apart at `speed` (m/s each).
fn blocks_apart(out: &str, speed: f64) -> String {
    let t = collision(out);
    let t = edit(
        &t,
        "initial_velocity = [-5.0, 0.0]",
        "initial_velocity = RIGHT",
    );
    let t = edit(
        &t,
        "initial_velocity = [5.0, 0.0]",
        &format!("initial_velocity = [{:?}, 0.0]", -speed),
    );
    edit(
        &t,
        "initial_velocity = RIGHT",
        &format!("initial_velocity = [{speed:?}, 0.0]"),
    )
}

#[test]
fn fragments_flying_beyond_max_extent_stop_the_run_and_keep_the_output() {
    // 5 km/s apart: the domain is [-0.102, 0.102] x [0, 0.05] m, a triangle next to the far
    // end starts 4.2 mm inside it, so it is 1 domain size (0.204 m) outside after
    // (0.204 + 0.0042) / 5e3 = 41.6 us
    let d = tempdir();
    let mut errs = Vec::new();
    for n in 1..=2 {
        let out = format!("out_{n}");
        let t = blocks_apart(&out, 5e3);
        let t = edit(&t, "friction = 0.0\n", "friction = 0.0\nmax_extent = 1.0\n");
        let t = edit(&t, "end = 6.0e-4", "end = 4.0e-4");
        let case = write(d.path(), &format!("fly_{n}.toml"), &t);
        let o = mpirun_one(n, &["run", case.to_str().unwrap(), "--quiet"], d.path());
        assert!(!o.status.success(), "expected failure\n{}", text(&o));
        let err = stderr(&o);
        for needle in [
            "more than contact.max_extent = 1 domain sizes outside the initial domain",
            "[-1.0200e-1, 1.0200e-1] x [0.0000e0, 5.0000e-2] m",
            "The output up to the last output time is kept",
        ] {
            assert!(
                err.contains(needle),
                "stderr lacks {needle:?}\n{}",
                text(&o)
            );
        }
        assert!(!err.contains("panicked"), "{}", text(&o));
        // printed once, by rank 0 (a collective failure)
        assert_eq!(err.matches("stopped at t = ").count(), 1, "{}", text(&o));
        let line = err
            .lines()
            .find(|l| l.starts_with("error: stopped at t = "))
            .unwrap_or_else(|| panic!("{}", text(&o)))
            .to_string();
        let t_stop = value_after(&line, "stopped at t = ");
        assert!((4.1e-5..4.3e-5).contains(&t_stop), "{line}");
        let x: f64 = line
            .split("reached (")
            .nth(1)
            .and_then(|r| r.split(',').next())
            .and_then(|v| v.parse().ok())
            .unwrap_or_else(|| panic!("{line}"));
        assert!(x.abs() > 0.102 + 0.204, "{line}");
        errs.push((t_stop, x.abs()));
    }
    // the same step on 1 and 2 ranks (the blocks fly symmetrically: either may be named)
    assert_eq!(errs[0], errs[1]);
    // the outputs at 0, 10, ..., 40 us are kept, readable, and the same on 1 and 2 ranks
    let x1 = d.path().join("out_1/contact_collision.xdmf");
    let x2 = d.path().join("out_2/contact_collision.xdmf");
    assert_same_fields(&x1, 128, 5, &[&x2]);
}

/// Runs the collision blocks moving apart at 5 m/s each on 1 rank; returns the summary and
/// the HDF5 file.
fn run_apart(d: &Path) -> (String, PathBuf) {
    let t = edit(
        &blocks_apart("out", 5.0),
        "interval = 1.0e-5",
        "interval = 2.0e-4",
    );
    let s = run_ok(1, d, "apart", &t);
    (s, d.join("out/contact_collision.h5"))
}

#[test]
fn blocks_that_never_meet_move_exactly_as_without_contact() {
    let d = tempdir();
    let (s, h5) = run_apart(d.path());
    let work = value_after(&s, "contact work ");
    assert!(work.abs() < 1e-20, "contact work {work}\n{s}");
    assert!(contact_stat(&s, "candidate rebuilds") >= 1.0, "{s}");
    // kinetic energy 2 x 1/2 (0.1 x 0.05 x 2700 kg/m) (5 m/s)^2 = 337.5 J/m, nothing else
    let kinetic = value_after(&s, "kinetic ");
    assert!((kinetic - 337.5).abs() < 1e-3, "{s}");
    for label in ["elastic ", ", joints ", "external work ", "damping "] {
        let v = value_after(&s, label);
        assert!(v.abs() < 1e-12, "{label}{v}\n{s}");
    }
    assert_eq!(value_after(&s, "broken joints "), 0.0);
    // every node moves with its block's velocity at every output: momentum and energy exact
    let script = format!(
        "import h5py, numpy as np, sys\n\
         f = h5py.File('{}', 'r')\n\
         p = f['mesh/points'][()]; tri = f['mesh/triangles'][()]\n\
         side = np.sign(p[tri].mean(axis=1)[:, 0])\n\
         v = np.repeat(side, 3) * 5.0\n\
         times = f['time'][()]; worst = 0.0\n\
         for k, t in enumerate(times):\n\
         \x20   u = f['steps'][str(k)]['displacement'][()]\n\
         \x20   worst = max(worst, float(np.max(np.abs(u[:, 0] - v * t))), float(np.max(np.abs(u[:, 1]))))\n\
         print(len(times), times[-1], worst)\n\
         sys.exit(0 if len(times) == 4 and abs(times[-1] - 6e-4) < 1e-12 and worst < 1e-12 else 1)\n",
        h5.display()
    );
    let o = python(&script);
    assert!(o.status.success(), "{}", text(&o));
}

/// Triangles of one intact block that share only a vertex are bonded (not candidates), so
/// round-off overlaps there count as no contact.
#[test]
fn blocks_that_never_meet_report_no_touching_pairs() {
    let d = tempdir();
    let (s, _) = run_apart(d.path());
    assert_eq!(contact_stat(&s, "touching"), 0.0, "{s}");
}

/// The energy guard has a round-off floor: bodies at rest are not stopped.
#[test]
fn blocks_at_rest_stay_at_rest() {
    let d = tempdir();
    let t = blocks_apart("out", 0.0);
    let s = run_ok(1, d.path(), "rest", &t);
    assert!(value_after(&s, "contact work ").abs() < 1e-20, "{s}");
    assert!(value_after(&s, "kinetic ") < 1e-12, "{s}");
}

/// The cooled wellbore's fracture network (the study case at element 0.05 m, to the first
/// heat step): its faces are in contact from t = 0, so the first Newton assemblies meet every
/// candidate pair at once. The tangent's preallocation holds them (pairs that straddle ranks
/// included: their rows are another rank's), so no assembly grows the matrix (PETSc would
/// copy the whole matrix for each row that overflows).
#[test]
fn newton_tangent_preallocation_holds_the_contact_pairs_on_1_and_2_ranks() {
    let d = tempdir();
    let study = std::fs::read_to_string(root().join("cases/studies/wellbore_network.toml"))
        .expect("the wellbore study case");
    let t = edit(&study, "element_size = 0.02\n", "element_size = 0.05\n");
    let t = edit(&t, "end = 3600.0\n", "end = 2.0\n");
    let t = edit(&t, "checkpoint_wall = 600.0\n", "");
    let mut pairs = Vec::new();
    for n in 1..=2 {
        let out = d.path().join(format!("out_{n}"));
        let t = edit(
            &t,
            "[output]\n",
            &format!("[output]\ndirectory = \"{}\"\n", out.display()),
        );
        let case = write(d.path(), &format!("wellbore_{n}.toml"), &t);
        let _one = MPI.lock().unwrap_or_else(|e| e.into_inner());
        let (o, s) = run_with_summary(n, &case, d.path());
        let summary = stdout(&o);
        assert!(contact_stat(&summary, "touching") > 100.0, "{summary}");
        if n == 2 {
            assert!(contact_stat(&summary, "contact ghosts") > 0.0, "{summary}");
        }
        assert_eq!(json_int(&s, "tangent_pattern_growths"), 0, "{n} ranks: {s}");
        // built again once the first candidate pairs were found, not at every assembly
        let rebuilds = json_int(&s, "tangent_pattern_rebuilds");
        assert!(rebuilds >= 1, "{n} ranks: {s}");
        assert!(
            rebuilds < json_int(&s, "tangent_assemblies"),
            "{n} ranks: {s}"
        );
        assert_eq!(json_int(&s, "unconverged"), 0, "{n} ranks: {s}");
        pairs.push(contact_stat(&summary, "candidate pairs"));
    }
    assert_eq!(pairs[0], pairs[1]);
}

//! Adaptive joints (`fracture.joints = "adaptive"`: intact joints as ties, activated at a
//! fraction of their strength): the explicit path stays bitwise rank-count independent while
//! joints activate and break; a restart continues bitwise; Newton agrees across rank counts
//! to its tolerance; bad settings get a clear error.

mod common;

use common::*;
use std::path::Path;

fn adaptive(case: &str) -> String {
    format!("{case}[fracture]\njoints = \"adaptive\"\n")
}

/// The summary JSON of a run.
fn summary(n: usize, case: &Path, dir: &Path) -> String {
    let (_, s) = run_with_summary(n, case, dir);
    s
}

#[test]
fn adaptive_cracking_is_bitwise_identical_on_1_2_3_ranks() {
    let d = tempdir();
    let mut xdmf = Vec::new();
    let mut events = Vec::new();
    for n in 1..=3 {
        let out = format!("out_{n}");
        let case = write(
            d.path(),
            &format!("crack_{n}.toml"),
            &adaptive(&cracking_case(&out)),
        );
        let s = summary(n, &case, d.path());
        assert!(s.contains("\"joint_mode\": \"adaptive\""), "{s}");
        // joints were activated and some broke (the test would be weak otherwise)
        assert!(json_int(&s, "activated_joints") > 0, "{s}");
        events.push(json_int(&s, "crack_events"));
        xdmf.push(d.path().join(out).join("crack.xdmf"));
    }
    assert!(events[0] > 0, "{events:?}");
    assert!(events.iter().all(|&e| e == events[0]), "{events:?}");
    assert_same_fields(&xdmf[0], 144, 3, &[&xdmf[1], &xdmf[2]]);
}

#[test]
fn adaptive_restart_on_2_ranks_continues_bitwise() {
    let d = tempdir();
    let long = |out: &str| {
        adaptive(
            &cracking_case(out)
                .replace("end = 1.0", "end = 3.0")
                .replace(
                    "interval = 0.5",
                    "interval = 0.25\ncheckpoint_interval = 0.25",
                ),
        )
    };
    write(d.path(), "case.toml", &long("ref"));
    let o = fdemtm(&["run", "case.toml", "--quiet"], d.path());
    assert!(o.status.success(), "{}", text(&o));
    let cut = write(d.path(), "cut.toml", &long("cut"));
    let out = stop_after_checkpoint(
        &["run", cut.to_str().unwrap(), "--quiet"],
        d.path(),
        &d.path().join("cut/crack.checkpoint.h5"),
    );
    assert_eq!(out.status.code(), Some(75), "{}", text(&out));
    let o = mpirun(
        2,
        &[
            "run",
            "cut.toml",
            "--quiet",
            "--restart",
            "cut/crack.checkpoint.h5",
        ],
        d.path(),
    );
    assert!(o.status.success(), "{}", text(&o));
    assert_same_fields(
        &d.path().join("cut/crack.xdmf"),
        144,
        13,
        &[&d.path().join("ref/crack.xdmf")],
    );
    assert_eq!(
        std::fs::read_to_string(d.path().join("cut/crack_cracks.csv")).unwrap(),
        std::fs::read_to_string(d.path().join("ref/crack_cracks.csv")).unwrap()
    );
}

/// Newton on the tie nodes (two unknowns per vertex group): 1, 2 and 3 ranks agree to the
/// equilibrium tolerance (1e-6 of the largest force), with joints activated and damaged
/// (measured with GMRES + GAMG, the adaptive joints' default: 2e-9 to 9e-8 relative in
/// displacement, stress and damage; 1e-11 to 3e-10 with MUMPS).
#[test]
fn adaptive_newton_agrees_on_1_2_3_ranks() {
    let d = tempdir();
    let mut h5 = Vec::new();
    let mut activated = Vec::new();
    for n in 1..=3 {
        let out = format!("out_{n}");
        let case = write(
            d.path(),
            &format!("newton_{n}.toml"),
            &adaptive(&damaging_case_newton(&out)),
        );
        let s = summary(n, &case, d.path());
        assert!(s.contains("\"equilibrium\": \"newton\""), "{s}");
        assert_eq!(json_int(&s, "unconverged"), 0, "{s}");
        assert_eq!(json_int(&s, "fallbacks"), 0, "{s}");
        activated.push(json_int(&s, "activated_joints"));
        h5.push(d.path().join(out).join("crack.h5"));
    }
    assert!(activated[0] > 0, "{activated:?}");
    assert!(
        activated.iter().all(|&a| a == activated[0]),
        "{activated:?}"
    );
    for other in &h5[1..] {
        for field in ["displacement", "stress_xx", "damage"] {
            let r = relative_difference(&h5[0], other, field);
            assert!(r < 1e-6, "{field}: relative difference {r:.3e}");
        }
    }
}

#[test]
fn bad_joint_settings_name_the_key() {
    let d = tempdir();
    for (extra, key, what) in [
        (
            "[fracture]\njoints = \"tied\"\n",
            "joints",
            "unknown joint mode",
        ),
        (
            "[fracture]\njoints = \"adaptive\"\nactivation = 1.5\n",
            "activation",
            "(0, 1]",
        ),
    ] {
        let case = write(
            d.path(),
            "bad.toml",
            &format!("{}{extra}", cracking_case("out")),
        );
        let o = fdemtm(&["run", case.to_str().unwrap(), "--quiet"], d.path());
        assert!(!o.status.success());
        let t = text(&o);
        assert!(t.contains(key) && t.contains(what), "{t}");
    }
}

/// Dynamic coupling (undamped central difference, the heat every 100 steps): a thermal shock
/// activates and breaks joints within 2e-5 s; 1 and 2 ranks are bitwise the same.
#[test]
fn adaptive_dynamic_run_is_bitwise_identical_on_1_and_2_ranks() {
    let d = tempdir();
    let mut xdmf = Vec::new();
    let mut counts = Vec::new();
    for n in 1..=2 {
        let out = format!("dyn_{n}");
        let case = cracking_case(&out)
            .replace(
                "equilibrium = \"relaxation\"\nmax_relaxation_steps = 4000",
                "coupling = \"dynamic\"\ndamping = 0.0",
            )
            .replace("end = 1.0", "end = 2e-5")
            .replace("interval = 0.5", "interval = 1e-5");
        assert!(case.contains("dynamic"));
        let case = write(d.path(), &format!("dyn_{n}.toml"), &adaptive(&case));
        let s = summary(n, &case, d.path());
        counts.push((
            json_int(&s, "activated_joints"),
            json_int(&s, "crack_events"),
        ));
        xdmf.push(d.path().join(out).join("crack.xdmf"));
    }
    assert!(counts[0].0 > 0 && counts[0].1 > 0, "{counts:?}");
    assert_eq!(counts[0], counts[1]);
    assert_same_fields(&xdmf[0], 144, 3, &[&xdmf[1]]);
}

//! Runs that survive: a stop signal gives a checkpoint, readable outputs and exit status 75; a
//! restart on another rank count continues bitwise (explicit heat, damped relaxation); kills
//! at random instants leave only consistent XDMF/HDF5 pairs; a restart refuses another case;
//! links planted at temporary names are not followed; a full disk keeps earlier outputs.

mod common;

use common::*;
use std::path::Path;
use std::process::{Command, Stdio};

/// The cracking case run longer, with outputs and checkpoints every 0.25 s.
fn long_case(out: &str) -> String {
    cracking_case(out)
        .replace("end = 1.0", "end = 4.0")
        .replace(
            "interval = 0.5",
            "interval = 0.25\ncheckpoint_interval = 0.25",
        )
}

/// Every XDMF in `dir` opens with meshio and names only datasets its HDF5 file has.
fn assert_consistent(dir: &Path) {
    let o = Command::new("python3")
        .arg(root().join("scripts/kill-restart.py"))
        .args(["--check-dir", dir.to_str().unwrap()])
        .output()
        .expect("python3");
    assert!(o.status.success(), "{}", text(&o));
}

fn same_csv(a: &Path, b: &Path) {
    assert_eq!(
        std::fs::read_to_string(a).unwrap(),
        std::fs::read_to_string(b).unwrap(),
        "{} and {} differ",
        a.display(),
        b.display()
    );
}

#[test]
fn sigterm_checkpoints_and_restarts_on_2_and_3_ranks_continue_bitwise() {
    let d = tempdir();
    write(d.path(), "case.toml", &long_case("ref"));
    let o = fdemtm(&["run", "case.toml", "--quiet"], d.path());
    assert!(o.status.success(), "{}", text(&o));

    // the same run, stopped by SIGTERM once its first checkpoint is on disk
    let cut = write(d.path(), "cut.toml", &long_case("cut"));
    let out = stop_after_checkpoint(
        &["run", cut.to_str().unwrap(), "--quiet"],
        d.path(),
        &d.path().join("cut/crack.checkpoint.h5"),
    );
    let log = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    // it may have finished before the signal arrived on a fast machine: then nothing to test
    assert_eq!(out.status.code(), Some(75), "{log}");
    assert!(log.contains("stopped by SIGTERM"), "{log}");
    let cut_dir = d.path().join("cut");
    assert!(cut_dir.join("crack.partial.xdmf").exists(), "{log}");
    assert!(!cut_dir.join("crack.xdmf").exists(), "{log}");
    assert_consistent(&cut_dir);

    // restart on 2 ranks; a copy of the stopped run restarts on 3
    let copy = d.path().join("cut3");
    std::fs::create_dir(&copy).unwrap();
    for f in files_in(&cut_dir) {
        std::fs::copy(&f, copy.join(f.file_name().unwrap())).unwrap();
    }
    for (n, dir) in [(2, "cut"), (3, "cut3")] {
        let ck = format!("{dir}/crack.checkpoint.h5");
        let o = mpirun(
            n,
            &[
                "run",
                "cut.toml",
                "--quiet",
                "--output-dir",
                dir,
                "--restart",
                &ck,
            ],
            d.path(),
        );
        assert!(o.status.success(), "{}", text(&o));
        let base = d.path().join(dir);
        assert!(!base.join("crack.partial.h5").exists());
        assert!(!base.join("crack_cracks.partial.csv").exists());
        assert_same_fields(
            &base.join("crack.xdmf"),
            144,
            17,
            &[&d.path().join("ref/crack.xdmf")],
        );
        same_csv(
            &base.join("crack_cracks.csv"),
            &d.path().join("ref/crack_cracks.csv"),
        );
    }
}

#[test]
fn kill_9_at_random_instants_then_restart_gives_the_uninterrupted_result() {
    let d = tempdir();
    write(d.path(), "case.toml", &long_case("out"));
    let o = Command::new("python3")
        .arg(root().join("scripts/kill-restart.py"))
        .args(["case.toml", "--kills", "2", "--ranks", "1,2", "--seed", "7"])
        .args(["--fdemtm", BIN, "--work", "kr"])
        .current_dir(d.path())
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .env("OMPI_MCA_btl_vader_single_copy_mechanism", "none")
        .env("RAYON_NUM_THREADS", "1")
        .output()
        .expect("python3");
    let log = text(&o);
    assert!(o.status.success(), "{log}");
    assert!(log.contains("2 of 2 passed"), "{log}");
}

#[test]
fn a_restart_refuses_a_changed_case_and_names_the_key() {
    let d = tempdir();
    let short = long_case("out").replace("end = 4.0", "end = 0.5");
    write(d.path(), "case.toml", &short);
    let o = fdemtm(&["run", "case.toml", "--quiet"], d.path());
    assert!(o.status.success(), "{}", text(&o));
    let ck = d.path().join("out/crack.checkpoint.h5");
    assert!(ck.exists());
    // the end and the output settings may change: a finished run is extended
    let longer = short
        .replace("end = 0.5", "end = 0.75")
        .replace("interval = 0.25\n", "interval = 0.125\n");
    write(d.path(), "longer.toml", &longer);
    let o = fdemtm(
        &[
            "run",
            "longer.toml",
            "--quiet",
            "--restart",
            ck.to_str().unwrap(),
        ],
        d.path(),
    );
    assert!(o.status.success(), "{}", text(&o));
    assert!(d.path().join("out/crack.xdmf").exists());
    // the physics may not
    write(
        d.path(),
        "other.toml",
        &short.replace("young_modulus = 50e9", "young_modulus = 60e9"),
    );
    let prev = d.path().join("out/crack.checkpoint.prev.h5");
    let o = fdemtm(
        &[
            "run",
            "other.toml",
            "--quiet",
            "--restart",
            prev.to_str().unwrap(),
        ],
        d.path(),
    );
    assert!(!o.status.success());
    let err = text(&o);
    assert!(err.contains("material[0].young_modulus"), "{err}");
    assert!(
        err.contains("differs from the case that wrote the checkpoint"),
        "{err}"
    );
}

#[test]
fn links_planted_at_temporary_names_are_not_followed() {
    let d = tempdir();
    write(d.path(), "case.toml", &cracking_case("out"));
    std::fs::create_dir(d.path().join("out")).unwrap();
    let victim = write(d.path(), "victim.txt", "precious");
    for name in [
        "crack.partial.h5",
        "crack.partial.xdmf.tmp",
        "crack.xdmf.tmp",
        "crack_cracks.csv.tmp",
        "crack.checkpoint.partial.h5",
    ] {
        std::os::unix::fs::symlink(&victim, d.path().join("out").join(name)).unwrap();
    }
    let o = fdemtm(&["run", "case.toml", "--quiet"], d.path());
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(std::fs::read_to_string(&victim).unwrap(), "precious");
    assert!(d.path().join("out/crack.xdmf").exists());
    assert_consistent(&d.path().join("out"));
}

/// A full disk (a small tmpfs; needs the right to mount, else the test says so and passes
/// without checking): a clear error, a non-zero exit, and the earlier complete output intact.
#[test]
fn a_full_disk_keeps_the_earlier_output_and_fails_clearly() {
    let d = tempdir();
    let mnt = d.path().join("disk");
    std::fs::create_dir(&mnt).unwrap();
    let m = Command::new("mount")
        .args([
            "-t",
            "tmpfs",
            "-o",
            "size=1200k",
            "tmpfs",
            mnt.to_str().unwrap(),
        ])
        .output();
    if !m.is_ok_and(|m| m.status.success()) {
        eprintln!("a_full_disk_...: cannot mount a tmpfs here, not checked");
        return;
    }
    let umount = || {
        let _ = Command::new("umount").arg(&mnt).status();
    };
    write(d.path(), "case.toml", &cracking_case("disk"));
    let o = fdemtm(&["run", "case.toml", "--quiet"], d.path());
    let before = std::fs::read(mnt.join("crack.h5"));
    let ok = o.status.success();
    // fill the disk, run again
    let fill = Command::new("dd")
        .args(["if=/dev/zero", "bs=1k", "count=100000"])
        .arg(format!("of={}", mnt.join("fill").display()))
        .stderr(Stdio::null())
        .status();
    let again = fdemtm(&["run", "case.toml", "--quiet"], d.path());
    let after = std::fs::read(mnt.join("crack.h5"));
    let xdmf = mnt.join("crack.xdmf").exists();
    umount();
    assert!(ok, "{}", text(&o));
    assert!(fill.is_ok());
    assert!(!again.status.success(), "a run on a full disk must fail");
    let err = text(&again);
    assert!(
        err.contains("No space left") || err.contains("write failed"),
        "{err}"
    );
    assert_eq!(
        before.unwrap(),
        after.unwrap(),
        "the earlier output changed"
    );
    assert!(xdmf, "the earlier XDMF was removed");
}

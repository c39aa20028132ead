//! The main job's case (`cases/hollow_cylinder_cracking.toml`) run to its first cracks (t = 30 s
//! instead of 300 s, to keep the suite short): it leaves its summary JSON with the adaptive heat
//! steps listed, its four PNGs and a field file that ParaView's Warp By Vector moves (where
//! ParaView is installed).

mod common;

use common::*;

#[test]
fn the_main_job_leaves_its_summary_plots_and_paraview_safe_fields() {
    let d = tempdir();
    let case_text = std::fs::read_to_string(root().join("cases/hollow_cylinder_cracking.toml"))
        .unwrap()
        .replace("end = 300.0", "end = 30.0")
        .replace("interval = 30.0", "interval = 15.0");
    assert!(case_text.contains("end = 30.0") && case_text.contains("[thermal.adaptive]"));
    let case = write(d.path(), "main.toml", &case_text);
    let o = fdemtm(&["run", case.to_str().unwrap(), "--quiet"], d.path());
    assert!(o.status.success(), "{}", text(&o));
    let out = d.path().join("out");
    let summary = std::fs::read_to_string(out.join("hollow_cylinder_cracking_summary.json"))
        .expect("the summary JSON");
    let v: serde_json::Value = serde_json::from_str(&summary).unwrap();
    let steps = v["heat_step_control"]["steps"]
        .as_array()
        .expect("steps listed");
    assert_eq!(steps.len() as u64, v["heat_steps"].as_u64().unwrap());
    let total: f64 = steps.iter().map(|s| s[1].as_f64().unwrap()).sum();
    assert!((total - 30.0).abs() < 1e-9, "steps sum to {total}");
    // the first cracks of this scene come at about 22 s (BENCHMARKS.md)
    assert!(v["crack_events"].as_u64().unwrap() > 0, "{summary}");
    for png in [
        "crack_pattern",
        "cracks_vs_time",
        "cracks_vs_temperature",
        "rose",
    ] {
        let p = out.join(format!("hollow_cylinder_cracking_{png}.png"));
        let bytes = std::fs::read(&p).unwrap_or_else(|_| panic!("{} missing", p.display()));
        assert!(
            bytes.starts_with(b"\x89PNG") && bytes.len() > 10_000,
            "{}",
            p.display()
        );
    }
    check_with_paraview(&out.join("hollow_cylinder_cracking.xdmf"), 3);
}

//! `fdemtm bench --mechanics-only` (the peer comparison) runs and writes the JSON object the
//! comparison needs, with the structured block it promises (2 N^2 triangles, joints on every
//! inner edge), on 1 and 2 ranks. Speed itself is measured in BENCHMARKS.md, never asserted.

mod common;

use common::*;

fn bench_json(ranks: usize, dir: &std::path::Path) -> serde_json::Value {
    let json = dir.join(format!("bench{ranks}.json"));
    let args = [
        "bench",
        "--mechanics-only",
        "--triangles",
        "2000",
        "--steps",
        "5",
        "--json",
        json.to_str().unwrap(),
    ];
    let o = if ranks == 1 {
        fdemtm(&args, dir)
    } else {
        mpirun(ranks, &args, dir)
    };
    assert!(o.status.success(), "{}", text(&o));
    serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap()
}

#[test]
fn mechanics_only_bench_reports_the_peer_comparison() {
    let dir = tempdir();
    for ranks in [1, 2] {
        let v = bench_json(ranks, dir.path());
        // 32 x 32 cells: 2048 triangles; inner edges 31 * 32 twice plus 1024 diagonals
        assert_eq!(v["triangles"], 2048, "{v}");
        assert_eq!(v["joints"], 3008, "{v}");
        assert_eq!(v["ranks"], ranks as u64, "{v}");
        assert!(v["threads"].as_u64().unwrap() >= 1);
        assert_eq!(v["steps"], 5);
        for key in [
            "s_per_step",
            "triangle_steps_per_s",
            "triangle_steps_per_cpu_s",
        ] {
            assert!(v[key].as_f64().unwrap() > 0.0, "{key}: {v}");
        }
        let bytes = v["bytes_per_triangle"].as_f64().unwrap();
        assert!((200.0..2000.0).contains(&bytes), "{v}");
        for phase in ["exchange", "triangles", "joints", "assembly", "integration"] {
            assert!(
                v["phases_s"][phase].as_f64().unwrap() >= 0.0,
                "{phase}: {v}"
            );
        }
        assert_eq!(v["phases_s"]["heat"], 0.0);
    }
}
